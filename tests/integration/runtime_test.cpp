// The multi-mode runtime on a kinematic plant (the measured state is the controller's reference configuration: no
// physics), configured by problems/icub/pick_box.yaml: every kind of switch blends the task references (and without
// the blend they jump: the control case), unsafe switches are refused with their reason, and nothing allocates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "locoman/control/runtime.hpp"
#include "locoman/experiment/run_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "test_paths.hpp"

namespace locoman::control {
namespace {

const io::RunConfig& config() {
  static const io::RunConfig c = io::loadRunConfig(locoman::testing::sourcePath("problems/icub/pick_box.yaml"));
  return c;
}

const std::vector<mocap::HumanSample>& nshift() {
  static const auto s = mocap::readHumanMotion(locoman::testing::sourcePath("data/xsens_recordings/N-shift"));
  return s;
}

// A perfect position-controlled robot: it is where the controller's reference configuration is.
class KinematicPlant {
 public:
  explicit KinematicPlant(const RuntimeSettings& settings) : model_(*config().robot.model), runtime_(model_, settings) {
    Eigen::VectorXd q = settings.robot.home;
    model::KinematicsData kin = model_.createData();
    kin.update(model_, q, Eigen::VectorXd::Zero(model_.nv()));
    const double z = 0.5 * (kin.framePose(model_, model_.frameId(settings.robot.frames.left_sole)).translation().z() +
                            kin.framePose(model_, model_.frameId(settings.robot.frames.right_sole)).translation().z());
    q[2] += settings.robot.sole.face_below_frame - z;
    measured_.q = q;
    measured_.v = Eigen::VectorXd::Zero(model_.nv());
    measured_.foot_contact[0] = measured_.foot_contact[1] = true;
    runtime_.reset(measured_);
  }
  const RuntimeOutput& tick(const OperatorInput& in, const mocap::HumanSample* h) noexcept {
    const RuntimeOutput& out = runtime_.step(measured_, in, h);
    measured_.t += runtime_.settings().wbc.dt;
    measured_.q = runtime_.referenceConfiguration();
    measured_.foot_contact[0] = out.contact[0];
    measured_.foot_contact[1] = out.contact[1];
    return out;
  }
  Runtime& runtime() noexcept { return runtime_; }
  double t() const noexcept { return measured_.t; }

 private:
  const model::RobotModel& model_;
  Runtime runtime_;
  MeasuredState measured_;
};

// The largest per-tick change of the references the runtime applies at the switches of a script that visits every
// kind of switch; and the allocations of every tick after the first.
struct Jumps {
  double com = 0.0;       // m
  double hand = 0.0;      // m
  double foot = 0.0;      // m, the swing targets and the contact poses of the feet in contact on both ticks
  double posture = 0.0;   // rad
  double q_ref = 0.0;     // rad, the servo references
  std::vector<std::string> visited;  // "from->to" of every accepted switch
  std::string posture_where, hand_where;
  int allocations = 0;
};

Jumps runScript(double blend_time) {
  RuntimeSettings s = config().runtime;
  s.switching.blend_time = blend_time;
  KinematicPlant plant(s);
  Runtime& rt = plant.runtime();
  const wbc::WholeBodyController& c = rt.controller();
  const int com = c.taskIndex("com"), lh = c.taskIndex("left_hand"), rh = c.taskIndex("right_hand");
  const int lf = c.taskIndex("left_foot"), rf = c.taskIndex("right_foot");
  TaskReferences prev;
  prev.resize(c, config().robot.model->nj());
  Eigen::VectorXd prev_q = Eigen::VectorXd::Zero(config().robot.model->nj());
  Jumps j;
  OperatorInput in;
  std::size_t sample = 0;
  int seen = 0;
  int measure_until = -1;
  double low_level_t0 = -1.0;
  for (int k = 0; k < 3000; ++k) {
    const double t = plant.t();
    in.clearEvents();
    in.velocity.setZero();
    const Mode m = rt.mode();
    if (k == 20) in.push({EventType::kSwitchMode, Mode::kWalking, -1, false});
    if (k > 20 && k < 320) in.velocity.x() = 0.1;
    if (k == 500) in.push({EventType::kStop, Mode::kStanding, -1, false});
    if (k > 500 && m == Mode::kStanding && rt.ticksIn(Mode::kPlayback) == 0 && k % 10 == 0) {
      in.push({EventType::kPlayPrimitive, Mode::kPlayback, rt.primitiveIndex("foot_spread_left"), false});
    }
    if (m == Mode::kStanding && rt.ticksIn(Mode::kPlayback) > 0 && rt.ticksIn(Mode::kLowLevel) == 0 && k % 10 == 0) {
      in.push({EventType::kSwitchMode, Mode::kLowLevel, -1, false});
    }
    const mocap::HumanSample* h = nullptr;
    if (m == Mode::kLowLevel) {
      if (low_level_t0 < 0.0) low_level_t0 = t;
      while (sample < nshift().size() && nshift()[sample].t <= t - low_level_t0) h = &nshift()[sample++];
      if (t - low_level_t0 > 6.0 && k % 10 == 0) in.push({EventType::kSwitchMode, Mode::kWalking, -1, false});
    }
    std::size_t allocations = 0;
    const RuntimeOutput* out = nullptr;
    {
      locoman::testing::ScopedAllocationCount count;
      out = &plant.tick(in, h);
      allocations = count.count();
    }
    if (k > 0) j.allocations += static_cast<int>(allocations);
    const TaskReferences& r = rt.references();
    // An accepted switch in this tick: from its tick to the end of its blend the references are measured (between
    // switches they move with the modes' own motion: the gait's steps, the operator's retargeted joints).
    for (; seen < rt.switchCount(); ++seen) {
      const SwitchRecord& sr = rt.switchRecord(seen);
      if (!sr.accepted) continue;
      j.visited.push_back(std::string(toString(sr.from)) + "->" + toString(sr.to));
      measure_until = k + 2 + static_cast<int>(std::lround(blend_time / s.wbc.dt));
    }
    if (k > 0 && k <= measure_until) {
      j.com = std::max(j.com, (r.tasks[com].position - prev.tasks[com].position).norm());
      for (const int i : {lh, rh}) j.hand = std::max(j.hand, (r.tasks[i].position - prev.tasks[i].position).norm());
      for (int side = 0; side < 2; ++side) {
        const int i = side == 0 ? lf : rf;
        if (r.tasks[i].enabled && prev.tasks[i].enabled) {
          j.foot = std::max(j.foot, (r.tasks[i].position - prev.tasks[i].position).norm());
        }
        if (r.contact[side] && prev.contact[side]) {
          j.foot = std::max(j.foot, (r.contact_pose[side].translation() - prev.contact_pose[side].translation()).norm());
        }
      }
      Eigen::Index worst = 0;
      const double dp = (r.posture - prev.posture).cwiseAbs().maxCoeff(&worst);
      if (dp > j.posture) {
        j.posture = dp;
        j.posture_where = std::string(toString(rt.mode())) + " t " + std::to_string(t) + " joint " +
                          config().robot.model->jointNames()[static_cast<std::size_t>(worst)];
      }
      const double dh = std::max((r.tasks[lh].position - prev.tasks[lh].position).norm(),
                                 (r.tasks[rh].position - prev.tasks[rh].position).norm());
      if (dh >= j.hand) j.hand_where = std::string(toString(rt.mode())) + " t " + std::to_string(t);
      j.q_ref = std::max(j.q_ref, (out->q_ref - prev_q).lpNorm<Eigen::Infinity>());
    }
    (void)copyReferences(r, prev);
    prev_q = out->q_ref;
  }
  return j;
}

TEST(Runtime, EverySwitchBlendsTheReferences) {
  const Jumps j = runScript(config().runtime.switching.blend_time);
  // Every kind of switch happened.
  for (const char* s : {"standing->walking", "walking->standing", "standing->playback", "playback->standing",
                        "standing->low_level", "low_level->walking"}) {
    EXPECT_NE(std::find(j.visited.begin(), j.visited.end(), s), j.visited.end()) << s;
  }
  // Through a switch's blend, per 10 ms tick: the CoM moves at most 0.25 m/s, a hand 0.3 m/s, a foot target
  // 0.2 m/s, a posture target 1 rad/s, a servo reference 1 rad/s (the fastest: a primitive's 0.5 s ramp-in onto its
  // first sample, within the switch's 1 s blend).
  EXPECT_LT(j.com, 0.0025);
  EXPECT_LT(j.hand, 0.003);
  EXPECT_LT(j.foot, 0.002);
  EXPECT_LT(j.posture, 0.01);
  EXPECT_LT(j.q_ref, 0.01);
  if (locoman::testing::allocationCountingAvailable()) {
    EXPECT_EQ(j.allocations, 0);
  }
  std::printf("[ blended ] per-tick jumps: CoM %.4f m, hands %.4f m (%s), feet %.4f m, posture %.4f rad (%s), q_ref "
              "%.4f rad\n",
              j.com, j.hand, j.hand_where.c_str(), j.foot, j.posture, j.posture_where.c_str(), j.q_ref);
}

TEST(Runtime, WithoutTheBlendTheReferencesJump) {
  // The control case: the same script with the blend off.
  const Jumps j = runScript(0.0);
  EXPECT_GT(std::max({j.com / 0.0025, j.hand / 0.003, j.posture / 0.01}), 4.0);
  std::printf("[ unblended ] per-tick jumps: CoM %.4f m, hands %.4f m, feet %.4f m, posture %.4f rad\n", j.com,
              j.hand, j.foot, j.posture);
}

// Runs the plant until `until` holds or `ticks` pass; events are pushed by `events(k)`.
template <class Events, class Until>
void runUntil(KinematicPlant& plant, int ticks, Events events, Until until, const mocap::HumanSample* (*mocap)(double) =
                                                                                nullptr) {
  OperatorInput in;
  for (int k = 0; k < ticks && !until(); ++k) {
    in.clearEvents();
    in.velocity.setZero();
    events(k, in);
    (void)plant.tick(in, mocap != nullptr ? mocap(plant.t()) : nullptr);
  }
}

TEST(Runtime, UnsafeSwitchesAreRefusedWithTheirReason) {
  KinematicPlant plant(config().runtime);
  Runtime& rt = plant.runtime();
  auto push = [&](Event e) {
    OperatorInput in;
    in.push(e);
    (void)plant.tick(in, nullptr);
    return rt.lastSwitch();
  };
  // A primitive that does not exist; a mode switch to the mode it is in.
  EXPECT_EQ(push({EventType::kPlayPrimitive, Mode::kPlayback, 99, false}).refusal, Refusal::kModeNotConfigured);
  EXPECT_EQ(push({EventType::kSwitchMode, Mode::kStanding, -1, false}).refusal, Refusal::kAlreadyInMode);
  // To walking; a second switch while the first one blends.
  EXPECT_TRUE(push({EventType::kSwitchMode, Mode::kWalking, -1, false}).accepted);
  EXPECT_EQ(push({EventType::kSwitchMode, Mode::kLowLevel, -1, false}).refusal, Refusal::kSwitchInProgress);
  // Walking: out of it only once the gait has stopped; a primitive only from standing.
  OperatorInput walk;
  walk.velocity.x() = 0.1;
  for (int k = 0; k < 250; ++k) (void)plant.tick(walk, nullptr);
  EXPECT_EQ(push({EventType::kSwitchMode, Mode::kLowLevel, -1, false}).refusal, Refusal::kStillWalking);
  EXPECT_EQ(push({EventType::kPlayPrimitive, Mode::kPlayback, 0, false}).refusal, Refusal::kNotFromThisMode);
  EXPECT_EQ(rt.mode(), Mode::kWalking);
  // Stopped: the switch to the low-level mode is accepted.
  runUntil(plant, 1500, [](int, OperatorInput&) {}, [&] {
    OperatorInput none;
    return rt.gait()->standing() && std::abs(rt.output().com_ref.x() - rt.gait()->stateX().com) < 1e-3;
  });
  for (int k = 0; k < 100; ++k) (void)plant.tick(OperatorInput{}, nullptr);
  EXPECT_TRUE(push({EventType::kSwitchMode, Mode::kLowLevel, -1, false}).accepted);
  // The low-level mode with the operator's weight on the right foot (N-shift): walking is refused while the CoM is
  // off the middle, and accepted once it is back.
  const double t0 = plant.t();
  std::size_t next = 0;
  bool refused_off_centre = false;
  OperatorInput in;
  const model::RobotModel& model = *config().robot.model;
  model::KinematicsData kin = model.createData();
  for (int k = 0; k < 1500; ++k) {
    in.clearEvents();
    const mocap::HumanSample* h = nullptr;
    while (next < nshift().size() && nshift()[next].t <= plant.t() - t0) h = &nshift()[next++];
    kin.update(model, rt.referenceConfiguration(), Eigen::VectorXd::Zero(model.nv()));
    const double y = kin.com().y();  // the feet at y = +-0.07: below -0.035 the offset o is beyond 0.75
    if (k > 400 && y < -0.035 && !refused_off_centre) {
      in.push({EventType::kSwitchMode, Mode::kWalking, -1, false});
      (void)plant.tick(in, h);
      refused_off_centre = !rt.lastSwitch().accepted && rt.lastSwitch().refusal == Refusal::kComNotCentred;
      continue;
    }
    (void)plant.tick(in, h);
  }
  EXPECT_TRUE(refused_off_centre);
  EXPECT_EQ(rt.mode(), Mode::kLowLevel);
  EXPECT_EQ(rt.refusedCount(), 6);
}

}  // namespace
}  // namespace locoman::control
