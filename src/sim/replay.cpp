#include "locoman/sim/replay.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "locoman/trajectory/player.hpp"
#include "sim/closed_loop.hpp"

namespace locoman::sim {

void ReplaySettings::validate() const {
  if (trajectory.empty()) throw std::invalid_argument("replay: no trajectory folder");
  auto nonNegative = [](double v, const char* what) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("replay: ") + what + " must be >= 0 s and finite, got " +
                                  std::to_string(v));
    }
  };
  nonNegative(start, "start");
  nonNegative(hold, "hold");
  if (!(ramp_in > 0.0) || !std::isfinite(ramp_in)) {
    throw std::invalid_argument("replay: ramp_in must be > 0 s, got " + std::to_string(ramp_in));
  }
  if (!(rate >= 0.5 && rate <= 2.0)) throw std::invalid_argument("replay: rate must be in [0.5, 2]");
  nonNegative(gap, "gap");
  if (!(max_duration > start) || !std::isfinite(max_duration)) {
    throw std::invalid_argument("replay: max_duration must be finite and after start, got " + std::to_string(max_duration));
  }
}

std::string ReplaySummary::text() const {
  std::ostringstream o;
  o.precision(6);
  o << "duration_s: " << duration << "\n";
  detail::writeCommonSummary(o, *this);
  o << "played: " << (played ? "yes" : "no") << "\n"
    << "playback_end_s: " << playback_end << "\n"
    << "trajectory_duration_s: " << trajectory_duration << "\n"
    << "target_spacing_m: " << target_spacing << "\n"
    << "final_spacing_m: " << final_spacing << "\n"
    << "spacing_error_m: " << spacing_error << "\n"
    << "max_slip_m: " << max_slip << "\n"
    << "playback_com_max_error_m: " << playback_com_max_error << "\n";
  return o.str();
}

namespace {

constexpr const char* kPrimitive = "replay";
constexpr const char* kFirst = "first";

double spacing(const Eigen::Vector3d& left, const Eigen::Vector3d& right) {
  return (left.head<2>() - right.head<2>()).norm();
}

}  // namespace

struct ReplaySimulation::Impl {
  ReplaySettings r;
  double dt = 0.01;
  double trajectory_duration = 0.0, target_spacing = 0.0;
  std::unique_ptr<ClosedLoop> loop;
  control::OperatorInput input;
  bool triggered = false, played = false, seen_playback = false;
  bool first_triggered = false, first_done = false, first_seen = false;
  double first_end = -1.0;
  double playback_end = -1.0;
  double playback_com_max = 0.0;
  // Slip: per side, the sole's ground point when its contact began.
  bool in_contact[2] = {false, false};
  Eigen::Vector2d touch[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  double max_slip = 0.0;
};

ReplaySimulation::ReplaySimulation(const model::RobotModel& model, const WalkSettings& settings,
                                   const ReplaySettings& replay)
    : impl_(std::make_unique<Impl>()) {
  replay.validate();
  settings.validate(model);
  Impl& d = *impl_;
  d.r = replay;
  d.dt = settings.wbc.dt;
  {
    // The target: the trajectory's own final soles (the alignment onto the feet is rigid in the ground plane).
    trajectory::TrajectoryPlayer player;
    trajectory::PlayerSettings ps;
    ps.dt = settings.wbc.dt;
    player.load(replay.trajectory, ps);
    d.trajectory_duration = player.trajectoryDuration();
    trajectory::Reference end = player.makeReference();
    player.sample(d.trajectory_duration, end);
    d.target_spacing = spacing(end.world_T_sole[0].translation(), end.world_T_sole[1].translation());
  }
  control::RuntimeSettings rs = detail::runtimeSettingsOf(settings);
  rs.start = control::Mode::kStanding;
  control::PlaybackSettings pb;
  pb.primitives.push_back({kPrimitive, replay.trajectory});
  if (!replay.first.empty()) pb.primitives.push_back({kFirst, replay.first});
  pb.ramp_in = replay.ramp_in;
  pb.rate = replay.rate;
  rs.playback = pb;
  LoopSettings ls;
  ls.sim = settings.sim;
  ls.fall = settings.fall;
  d.loop = std::make_unique<ClosedLoop>(model, rs, ls);
}

ReplaySimulation::~ReplaySimulation() = default;

double ReplaySimulation::duration() const noexcept {
  const Impl& d = *impl_;
  return d.r.max_duration;
}

void ReplaySimulation::run(const std::function<void(const LoopSample&)>& on_sample) {
  Impl& d = *impl_;
  const double T = duration();
  const bool chained = !d.r.first.empty();
  auto play = [&](const char* name) {
    control::Event e;
    e.type = control::EventType::kPlayPrimitive;
    e.primitive = d.loop->runtime().primitiveIndex(name);
    (void)d.input.push(e);
  };
  while (d.loop->time() + 0.5 * d.dt < T && !(d.played && d.loop->time() + 0.5 * d.dt >= d.playback_end + d.r.hold)) {
    d.input.clearEvents();
    const double t = d.loop->time() + 0.5 * d.dt;
    if (chained && !d.first_triggered && t >= d.r.start) {
      play(kFirst);
      d.first_triggered = true;
    }
    if (!d.triggered && (chained ? d.first_done && t >= d.first_end + d.r.gap : t >= d.r.start)) {
      play(kPrimitive);
      d.triggered = true;
    }
    const bool ok = d.loop->tick(d.input, nullptr);
    const LoopSample& s = d.loop->sample();
    if (chained && !d.first_done) {
      // The first primitive: not measured.
      if (s.mode == control::Mode::kPlayback) {
        d.first_seen = true;
      } else if (d.first_seen && s.mode == control::Mode::kStanding && !s.switching) {
        d.first_done = true;
        d.first_end = s.walk.t;
      }
    } else if (s.mode == control::Mode::kPlayback) {
      d.seen_playback = true;
      d.playback_com_max = std::max(d.playback_com_max, (s.walk.com - s.walk.com_ref).norm());
    } else if (d.seen_playback && !d.played && s.mode == control::Mode::kStanding) {
      d.played = true;
      d.playback_end = s.walk.t;
    }
    for (int side = 0; side < 2; ++side) {
      const Eigen::Vector2d p = s.walk.sole_position[side].head<2>();
      if (s.walk.contact[side] && !d.in_contact[side]) d.touch[side] = p;
      if (s.walk.contact[side]) d.max_slip = std::max(d.max_slip, (p - d.touch[side]).norm());
      d.in_contact[side] = s.walk.contact[side];
    }
    if (on_sample) on_sample(s);
    if (!ok) break;
  }
}

ReplaySummary ReplaySimulation::summary() const {
  const Impl& d = *impl_;
  ReplaySummary out;
  detail::copyStatistics(d.loop->statistics(), out);
  out.played = d.played;
  out.playback_end = d.playback_end;
  out.trajectory_duration = d.trajectory_duration;
  out.target_spacing = d.target_spacing;
  const LoopSample& s = d.loop->sample();
  out.final_spacing = spacing(s.walk.sole_position[0], s.walk.sole_position[1]);
  out.spacing_error = std::abs(out.final_spacing - out.target_spacing);
  out.max_slip = d.max_slip;
  out.playback_com_max_error = d.playback_com_max;
  return out;
}

const ClosedLoop& ReplaySimulation::loop() const noexcept { return *impl_->loop; }

}  // namespace locoman::sim
