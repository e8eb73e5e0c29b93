#include "locoman/experiment/run.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "locoman/input/timeline.hpp"
#include "locoman/mocap/recording.hpp"

namespace locoman::experiment {

namespace {

// The distance (m) from a point to the surface of a box (0 inside).
double distanceToBox(const Eigen::Vector3d& p, const Eigen::Isometry3d& world_T_box, const Eigen::Vector3d& size) {
  const Eigen::Vector3d local = world_T_box.inverse() * p;
  const Eigen::Vector3d outside = (local.cwiseAbs() - 0.5 * size).cwiseMax(0.0);
  return outside.norm();
}

}  // namespace

struct Run::Impl {
  io::RunConfig c;
  std::unique_ptr<sim::ClosedLoop> loop;
  input::ScriptedTimeline timeline;
  bool has_timeline = false;
  std::vector<std::string> primitives;
  control::OperatorInput input;
  std::function<void(double, control::OperatorInput&)> overlay;
  // Mocap playback on the run's clock.
  std::vector<mocap::HumanSample> samples;  // t already scaled by 1 / rate, from 0
  std::size_t next = 0;
  mocap::HumanSample held;                  // the lead-in's sample
  int object = -1;                          // index of the tracked object
  Eigen::Vector3d object_size = Eigen::Vector3d::Zero();
  double object_z0 = 0.0;
  RunSample sample;
  // Statistics.
  RunSummary stats;
  control::Mode last_mode = control::Mode::kStanding;
  int switches_seen = 0;
  double waist0 = 0.0;
  double back_start_x = 0.0, back_start_y = 0.0;
  bool walking_back = false;
  bool low_level_seen = false;

  explicit Impl(const io::RunConfig& config) : c(config) {}

  const mocap::HumanSample* mocapAt(double t) noexcept {
    if (!c.mocap) return nullptr;
    const io::MocapPlayback& m = *c.mocap;
    if (t < m.start - m.lead_in - 1e-9) return nullptr;
    if (t < m.start - 1e-9) {
      held.t = t - m.start;  // the operator stands still: the sample clock runs on
      return &held;
    }
    const mocap::HumanSample* out = nullptr;
    while (next < samples.size() && m.start + samples[next].t <= t + 1e-9) out = &samples[next++];
    return out;
  }
};

Run::Run(const io::RunConfig& config) : impl_(std::make_unique<Impl>(config)) {
  Impl& d = *impl_;
  d.loop = std::make_unique<sim::ClosedLoop>(*config.robot.model, config.runtime, config.loop);
  if (config.runtime.playback) {
    for (const auto& p : config.runtime.playback->primitives) d.primitives.push_back(p.name);
  }
  if (!config.timeline_file.empty()) {
    d.timeline.configure(input::readTimeline(config.timeline_file), d.primitives);
    d.has_timeline = true;
  }
  if (config.mocap) {
    const io::MocapPlayback& m = *config.mocap;
    std::vector<mocap::HumanSample> all = mocap::readHumanMotion(m.recording, m.take);
    for (auto& s : all) {
      if (m.until > 0.0 && s.t > m.until + 1e-9) break;
      s.t /= m.rate;
      d.samples.push_back(s);
    }
    d.held = d.samples.front();
  }
  for (std::size_t i = 0; i < config.loop.sim.objects.size(); ++i) {
    if (config.loop.sim.objects[i].name != config.tracked_object) continue;
    d.object = static_cast<int>(i);
    d.object_size = config.loop.sim.objects[i].size;
    d.object_z0 = config.loop.sim.objects[i].world_T_box.translation().z();
  }
  d.stats.has_object = d.object >= 0;
  d.stats.min_torque_margin_low_level = std::numeric_limits<double>::infinity();
  d.last_mode = d.loop->runtime().mode();
}

Run::~Run() = default;

bool Run::tick() {
  Impl& d = *impl_;
  const double t = d.loop->time();
  if (d.has_timeline) {
    d.timeline.read(t, d.input);
  } else {
    d.input.clearEvents();
  }
  if (d.overlay) d.overlay(t, d.input);
  const mocap::HumanSample* h = d.mocapAt(t);
  const bool ok = d.loop->tick(d.input, h);
  RunSample& s = d.sample;
  s.loop = d.loop->sample();
  s.mocap_sample = h != nullptr;
  const double dt = d.c.runtime.wbc.dt;
  RunSummary& st = d.stats;
  const control::Mode mode = s.loop.mode;
  st.time_in[static_cast<int>(mode)] += dt;
  // Switches since the last tick (the runtime's log; a refused series is reported once).
  const control::Runtime& rt = d.loop->runtime();
  for (; d.switches_seen < rt.switchCount(); ++d.switches_seen) {
    const control::SwitchRecord& r = rt.switchRecord(d.switches_seen - std::max(0, rt.switchCount() -
                                                                                     control::Runtime::switchLogCapacity()));
    if (!r.accepted) ++st.refused;
    const bool repeat = !r.accepted && !st.switches.empty() && !st.switches.back().accepted &&
                        st.switches.back().to == r.to && st.switches.back().reason == control::toString(r.refusal);
    if (repeat) continue;
    st.switches.push_back({r.t, r.from, r.to, r.accepted, r.accepted ? "" : control::toString(r.refusal),
                           r.blend_time});
  }
  if (mode == control::Mode::kLowLevel && d.last_mode != control::Mode::kLowLevel) {
    d.waist0 = s.loop.walk.base_position.z();
  }
  if (mode == control::Mode::kLowLevel) {
    st.max_waist_drop = std::max(st.max_waist_drop, d.waist0 - s.loop.walk.base_position.z());
    st.min_torque_margin_low_level = std::min(st.min_torque_margin_low_level, s.loop.walk.torque_margin);
  }
  if (mode == control::Mode::kLowLevel) d.low_level_seen = true;
  // The walk back: from the first switch to walking after the low-level mode (directly, or through standing and a
  // primitive that returns the feet).
  if (mode == control::Mode::kWalking && d.last_mode != control::Mode::kWalking && d.low_level_seen &&
      !d.walking_back) {
    d.walking_back = true;
    d.back_start_x = s.loop.walk.base_position.x();
    d.back_start_y = s.loop.walk.base_position.y();
  }
  if (d.walking_back) {
    st.walked_back = std::hypot(s.loop.walk.base_position.x() - d.back_start_x,
                                s.loop.walk.base_position.y() - d.back_start_y);
  }
  d.last_mode = mode;
  if (d.object >= 0) {
    const sim::Simulator& sim = d.loop->simulator();
    s.has_object = true;
    s.world_T_object = sim.objectPose(d.object);
    s.object_lift = s.world_T_object.translation().z() - d.object_z0;
    double worst = 0.0;
    for (const std::string& link : d.c.loop.sim.grasp_links) {
      worst = std::max(worst, distanceToBox(sim.framePose(link).translation(), s.world_T_object, d.object_size));
    }
    s.hand_to_object = worst;
    st.max_lift = std::max(st.max_lift, s.object_lift);
    const bool up = s.object_lift >= d.c.lift_height;
    if (up) {
      st.held_time += dt;
      st.max_hand_to_object = std::max(st.max_hand_to_object, s.hand_to_object);
    }
    st.lift_at_end = s.object_lift;
    st.held_at_end = up;
  }
  return ok;
}

void Run::run(const std::function<void(const RunSample&)>& on_sample) {
  const double dt = impl_->c.runtime.wbc.dt;
  while (impl_->loop->time() + 0.5 * dt < impl_->c.duration) {
    const bool ok = tick();
    if (on_sample) on_sample(impl_->sample);
    if (!ok) break;
  }
}

const RunSample& Run::sample() const noexcept { return impl_->sample; }
void Run::setInputOverlay(std::function<void(double, control::OperatorInput&)> overlay) {
  impl_->overlay = std::move(overlay);
}
const control::OperatorInput& Run::input() const noexcept { return impl_->input; }
sim::ClosedLoop& Run::loop() noexcept { return *impl_->loop; }
const sim::ClosedLoop& Run::loop() const noexcept { return *impl_->loop; }
const io::RunConfig& Run::config() const noexcept { return impl_->c; }
const std::vector<std::string>& Run::primitives() const noexcept { return impl_->primitives; }

RunSummary Run::summary() const {
  RunSummary out = impl_->stats;
  out.loop = impl_->loop->statistics();
  out.lifted = out.has_object && out.max_lift >= impl_->c.lift_height;
  if (!std::isfinite(out.min_torque_margin_low_level)) out.min_torque_margin_low_level = 0.0;
  return out;
}

std::string RunSummary::text() const {
  std::ostringstream o;
  o.precision(6);
  o << "duration_s: " << loop.duration << "\n"
    << "fell: " << (loop.fell ? "yes" : "no") << "\n";
  if (loop.fell) o << "fall_time_s: " << loop.fall_time << "\n" << "fall_reason: " << loop.fall_reason << "\n";
  o << "com_rms_error_m: " << loop.com_rms_error << "\n"
    << "com_max_error_m: " << loop.com_max_error << "\n"
    << "zmp_in_support_share: " << loop.zmp_in_support_share << "\n"
    << "cop_margin_min_m: " << loop.cop_margin_min << "\n"
    << "cop_margin_p05_m: " << loop.cop_margin_p05 << "\n"
    << "zmp_error_rms_m: " << loop.zmp_error_rms << "\n"
    << "worst_joint_limit_margin_rad: " << loop.worst_position_margin << "\n"
    << "worst_torque_margin_Nm: " << loop.worst_torque_margin << "\n"
    << "controller_time_median_us: " << loop.controller_median * 1e6 << "\n"
    << "controller_time_p99_us: " << loop.controller_p99 * 1e6 << "\n"
    << "real_time_factor: " << loop.real_time_factor << "\n"
    << "controller_failures: " << loop.controller_failures << "\n"
    << "pushes: " << loop.disturbances.pushes << "\n"
    << "push_impulse_Ns: " << loop.disturbances.push_impulse << "\n"
    << "input_lost_ticks: " << loop.disturbances.input_lost_ticks << "\n"
    << "nonfinite_joint_commands: " << loop.disturbances.nonfinite_commands << "\n";
  sim::writeEstimationSummary(o, loop.estimation);
  for (int m = 0; m < control::kNumModes; ++m) {
    o << "time_in_" << control::toString(static_cast<control::Mode>(m)) << "_s: " << time_in[m] << "\n";
  }
  int accepted = 0;
  for (const auto& s : switches) accepted += s.accepted ? 1 : 0;
  o << "switches_accepted: " << accepted << "\n" << "switches_refused: " << refused << "\n";
  for (const auto& s : switches) {
    o << "switch: t " << s.t << " s, " << control::toString(s.from) << " -> " << control::toString(s.to) << ", ";
    if (s.accepted) {
      o << "accepted, blend " << s.blend_time << " s\n";
    } else {
      o << "refused: " << s.reason << "\n";
    }
  }
  o << "low_level_max_waist_drop_m: " << max_waist_drop << "\n"
    << "low_level_min_torque_margin_Nm: " << min_torque_margin_low_level << "\n"
    << "walked_back_m: " << walked_back << "\n";
  if (has_object) {
    o << "object_max_lift_m: " << max_lift << "\n"
      << "object_lifted: " << (lifted ? "yes" : "no") << "\n"
      << "object_held_s: " << held_time << "\n"
      << "object_held_at_end: " << (held_at_end ? "yes" : "no") << "\n"
      << "object_lift_at_end_m: " << lift_at_end << "\n"
      << "hand_to_object_max_while_lifted_m: " << max_hand_to_object << "\n";
  }
  return o.str();
}

}  // namespace locoman::experiment
