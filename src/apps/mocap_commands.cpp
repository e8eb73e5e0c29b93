// `locoman mocap`: information about a motion recording (Xsens YARP logs, MVNX, BVH) and its replay
// as an Xsens MVN network stream (MXTP over UDP).
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "locoman/core/error.hpp"
#include "locoman/mocap/bvh_reader.hpp"
#include "locoman/mocap/mvnx_reader.hpp"
#include "locoman/mocap/mxtp_network.hpp"
#include "locoman/mocap/recording.hpp"

namespace locoman::apps {

namespace {

namespace fs = std::filesystem;

struct MocapOptions {
  std::string recording;
  int take = 0;
  std::string to = "127.0.0.1:9763";
  double rate = 1.0;
  int loops = 1;
  double bvh_unit = 0.01;
};

std::string extensionOf(const fs::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

const char* alignmentName(mocap::StreamAlignment a) {
  switch (a) {
    case mocap::StreamAlignment::kAbsent:
      return "absent";
    case mocap::StreamAlignment::kTimestamp:
      return "aligned by timestamp";
    case mocap::StreamAlignment::kStreamStart:
      return "aligned by stream start (separate dump session)";
  }
  return "";
}

void printStream(const mocap::StreamInfo& s) {
  if (!s.present) {
    std::printf("  %-14s absent\n", s.name.empty() ? "(stream)" : s.name.c_str());
    return;
  }
  std::printf("  %-14s %5d samples  %7.3f s  %6.1f Hz  %s", s.name.c_str(), s.samples, s.duration(),
              s.rate_hz, alignmentName(s.alignment));
  if (s.held_samples > 0) std::printf(", %d samples outside its span held", s.held_samples);
  std::printf("\n");
}

/// Loads any supported recording as samples; prints what it is when `verbose`.
std::vector<mocap::HumanSample> load(const MocapOptions& o, bool verbose) {
  const fs::path path(o.recording);
  if (fs::is_directory(path)) {
    const mocap::Recording rec = mocap::readRecording(path, o.take);
    if (verbose) {
      std::printf("recording: %s (Xsens YARP data-dumper logs), take %d of %d\n",
                  path.string().c_str(), rec.take, mocap::countTakes(path));
      std::printf("duration: %.3f s, %zu samples on the joint-angle time base (%.1f Hz)\n",
                  rec.duration(), rec.samples.size(), rec.joint_angles.rate_hz);
      std::printf("streams:\n");
      printStream(rec.joint_angles);
      mocap::StreamInfo pose = rec.pose;
      if (pose.name.empty()) pose.name = "pos";
      printStream(pose);
      mocap::StreamInfo com = rec.com;
      if (com.name.empty()) com.name = "COM";
      printStream(com);
    }
    return rec.samples;
  }
  const std::string ext = extensionOf(path);
  if (ext == ".mvnx") {
    mocap::MvnxFile f = mocap::readMvnx(path);
    if (verbose) {
      const auto& fr = f.frames;
      std::printf("recording: %s (MVNX version %d, MVN %s%s%s)\n", path.string().c_str(), f.version,
                  f.mvn_version.c_str(), f.configuration.empty() ? "" : ", configuration ",
                  f.configuration.c_str());
      std::printf("duration: %.3f s, %zu frames at %.1f Hz (+ %zu reference frames)\n",
                  fr.back().t - fr.front().t, fr.size(), f.frame_rate, f.reference_frames.size());
      std::printf(
          "streams: segment poses %s, joint angles %s, centre of mass %s, foot contacts %s\n",
          fr.front().has_segment_poses ? "yes" : "no", fr.front().has_joint_angles ? "yes" : "no",
          fr.front().has_com ? "yes" : "no", fr.front().has_foot_contacts ? "yes" : "no");
    }
    const double t0 = f.frames.front().t;
    for (auto& s : f.frames) s.t -= t0;
    return f.frames;
  }
  if (ext == ".bvh") {
    const mocap::BvhMotion m = mocap::readBvh(path);
    const mocap::BvhMvnMap map = mocap::mapBvhToMvn(m);
    if (verbose) {
      std::printf("recording: %s (BVH, %zu joints, %d channels)\n", path.string().c_str(),
                  m.joints.size(), m.num_channels);
      std::printf("duration: %.3f s, %d frames at %.1f Hz\n", (m.numFrames() - 1) * m.frame_time,
                  m.numFrames(), 1.0 / m.frame_time);
      std::printf(
          "streams: MVN segments mapped %d/23, MVN joints mapped %d/22 (segment poses %s, joint "
          "angles %s)\n",
          map.segmentsMapped(), map.jointsMapped(), map.segmentsMapped() == 23 ? "yes" : "no",
          map.jointsMapped() == 22 ? "yes" : "no");
    }
    mocap::BvhConversion conv;
    conv.unit_to_m = o.bvh_unit;
    return mocap::toHumanSamples(m, conv);
  }
  throw ParseError(
      path.string(), 0,
      "unknown recording kind: expected a folder of Xsens YARP logs, a .mvnx or a .bvh file");
}

int runInfo(const MocapOptions& o) {
  (void)load(o, true);
  return kExitOk;
}

int runReplay(const MocapOptions& o) {
  const mocap::mxtp::Endpoint to = mocap::mxtp::parseEndpoint(o.to);
  const std::vector<mocap::HumanSample> samples = load(o, false);
  mocap::mxtp::Sender sender(to);
  mocap::mxtp::ReplayOptions ro;
  ro.rate = o.rate;
  ro.loops = o.loops;
  std::printf("replaying %zu samples (%.3f s) to %s:%u at rate %g%s\n", samples.size(),
              samples.empty() ? 0.0 : samples.back().t, to.address.c_str(),
              static_cast<unsigned>(to.port), o.rate,
              o.rate == 0.0 ? " (as fast as possible)" : "");
  std::fflush(stdout);
  const mocap::mxtp::ReplayResult r = mocap::mxtp::replay(samples, sender, ro);
  std::printf("sent %d samples in %llu datagrams in %.3f s, %llu send errors\n", r.samples_sent,
              static_cast<unsigned long long>(r.datagrams_sent), r.wall_seconds,
              static_cast<unsigned long long>(r.send_errors));
  return r.send_errors == 0 ? kExitOk : kExitFailed;
}

}  // namespace

void addMocapCommands(CLI::App& app, Job& job) {
  CLI::App* m = app.add_subcommand(
      "mocap", "Human motion capture: recording information, replay as an MVN network stream");
  m->require_subcommand(1);
  auto opt = std::make_shared<MocapOptions>();

  CLI::App* info = m->add_subcommand("info", "Print duration, rates and streams of a recording");
  info->add_option("--recording", opt->recording,
                   "Xsens recording folder (YARP logs), .mvnx or .bvh file")
      ->required()
      ->check(CLI::ExistingPath);
  info->add_option("--take", opt->take,
                   "Take of an Xsens recording folder (0: no suffix, 1: _00001, ...)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  info->callback([&job, opt] { job = [opt] { return runInfo(*opt); }; });

  CLI::App* replay = m->add_subcommand(
      "replay",
      "Send a recording as Xsens MVN network-stream datagrams (MXTP 02, 20, 24) over UDP");
  replay
      ->add_option("--recording", opt->recording,
                   "Xsens recording folder (YARP logs), .mvnx or .bvh file")
      ->required()
      ->check(CLI::ExistingPath);
  replay
      ->add_option("--take", opt->take,
                   "Take of an Xsens recording folder (0: no suffix, 1: _00001, ...)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  replay->add_option("--to", opt->to, "Destination A.B.C.D:PORT")->capture_default_str();
  replay->add_option("--rate", opt->rate, "Playback speed (1 = real time, 0 = as fast as possible)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  replay->add_option("--loops", opt->loops, "Times to play the recording")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  replay
      ->add_option("--bvh-unit", opt->bvh_unit,
                   "Length unit of a BVH file in m (0.01: cm; CMU ASF units: 0.05644)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  replay->callback([&job, opt] { job = [opt] { return runReplay(*opt); }; });
}

}  // namespace locoman::apps
