// Prototype of the paper's experiment (walk to a box, switch to low-level, squat and pick it up).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "locoman/experiment/retarget_sim_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/loop.hpp"
#include "locoman/sim/retargeting.hpp"
#include "test_paths.hpp"

namespace locoman::sim {
namespace {

TEST(PickBox, DISABLED_Prototype) {
  const io::WalkConfig walk = io::loadWalkConfig(locoman::testing::sourcePath("problems/icub/walk.yaml"));
  const io::RetargetSimConfig ret =
      io::loadRetargetSimConfig(locoman::testing::sourcePath("problems/icub/retarget.yaml"));
  const auto& model = *walk.robot.model;
  control::RuntimeSettings rs;
  rs.wbc = walk.settings.wbc;
  auto add = [&](const char* name, const char* type, const char* frame, double gain, double weight) {
    wbc::TaskSettings t;
    t.name = name;
    t.type = type;
    t.frame = frame;
    t.gain = gain;
    t.weight = weight;
    rs.wbc.tasks.push_back(t);
  };
  add("left_hand", std::getenv("HANDPOSE") ? "pose" : "position", "l_hand_dh_frame", 5.0, std::getenv("HANDW") ? std::atof(std::getenv("HANDW")) : 1.0);
  add("right_hand", std::getenv("HANDPOSE") ? "pose" : "position", "r_hand_dh_frame", 5.0, std::getenv("HANDW") ? std::atof(std::getenv("HANDW")) : 1.0);
  if (std::getenv("HANDSREL")) {
    wbc::TaskSettings t;
    t.name = "hands";
    t.type = "relative_position";
    t.frame = "r_hand_dh_frame";
    t.parameters.setString("relative_to", "l_hand_dh_frame");
    t.parameters.setString("expressed_in", "world");
    t.gain = 5.0;
    t.weight = std::atof(std::getenv("HANDSREL"));
    t.enabled = false;
    rs.wbc.tasks.push_back(t);
  }
  rs.robot.frames = walk.settings.frames;
  rs.robot.sole = walk.settings.sole;
  rs.robot.home = walk.settings.home;
  rs.start = control::Mode::kStanding;
  control::WalkingSettings w;
  w.gait = walk.settings.gait;
  rs.walking = w;
  control::LowLevelSettings l;
  l.retarget = ret.settings.retarget;
  l.stabilizer = ret.settings.stabilizer;
  l.foot = ret.settings.foot;
  l.support = ret.settings.support;
  l.com_height_from_waist = 1.0;
  l.com_height_rate_limit = std::getenv("ZRATE") ? std::atof(std::getenv("ZRATE")) : 0.0;
  l.max_com_drop = std::getenv("MAXDROP") ? std::atof(std::getenv("MAXDROP")) : 0.0;
  l.posture_rate_limit = std::getenv("QRATE") ? std::atof(std::getenv("QRATE")) : 0.0;
  l.stabilizer_state = std::getenv("STABCMD") ? control::StabilizerState::kCommand : ret.settings.stabilizer_state;
  l.measured_velocity_filter = ret.settings.measured_velocity_filter;
  l.grip.enabled = true;
  l.grip.release_distance = std::getenv("RELEASE") ? std::atof(std::getenv("RELEASE")) : 0.5;
  l.grip.squeeze = std::getenv("SQUEEZE") ? std::atof(std::getenv("SQUEEZE")) : 0.03;
  rs.low_level = l;
  LoopSettings ls;
  ls.sim = walk.settings.sim;
  ls.fall = walk.settings.fall;
  ls.sim.grasp_links = {"l_hand", "r_hand"};
  ls.sim.grasp_weld = std::getenv("WELD") != nullptr;
  ls.sim.grasp_friction = std::getenv("HANDMU") ? std::atof(std::getenv("HANDMU")) : 0.0;
  ls.sim.grasp_effort_scale = std::getenv("GES") ? std::atof(std::getenv("GES")) : 0.2;
  const double bx = std::getenv("BOXX") ? std::atof(std::getenv("BOXX")) : 1.4;
  const double bz = std::getenv("BOXZ") ? std::atof(std::getenv("BOXZ")) : 0.30;
  const double bw = std::getenv("BOXW") ? std::atof(std::getenv("BOXW")) : 0.2;
  if (!std::getenv("NOBOX")) {
    SceneBox stand;
    stand.name = "stand";
    const double bh0 = std::getenv("BOXH") ? std::atof(std::getenv("BOXH")) : 0.12;
    stand.size = Eigen::Vector3d(0.1, std::getenv("STANDW") ? std::atof(std::getenv("STANDW")) : 0.1, bz - 0.5 * bh0);
    const double by = std::getenv("BOXY") ? std::atof(std::getenv("BOXY")) : 0.0;
    stand.world_T_box.translation() = Eigen::Vector3d(bx, by, 0.5 * (bz - 0.5 * bh0));
    SceneBox box;
    box.name = "box";
    const double bd = std::getenv("BOXD") ? std::atof(std::getenv("BOXD")) : 0.08;
    const double bh = std::getenv("BOXH") ? std::atof(std::getenv("BOXH")) : 0.12;
    box.size = Eigen::Vector3d(bd, bw, bh);
    box.mass = 0.3;
    box.friction = std::getenv("BOXMU") ? std::atof(std::getenv("BOXMU")) : 1.0;
    stand.friction = box.friction;
    box.world_T_box.translation() = Eigen::Vector3d(bx, by, bz);
    ls.sim.objects = {stand, box};
  }
  ClosedLoop loop(model, rs, ls);
  auto samples = mocap::readRecording(locoman::testing::sourcePath("data/xsens_recordings/N-box")).samples;
  const double tscale = std::getenv("TSCALE") ? std::atof(std::getenv("TSCALE")) : 1.0;
  for (auto& smp : samples) smp.t *= tscale;
  const double walk_time = std::getenv("WALKT") ? std::atof(std::getenv("WALKT")) : 7.0;
  const double cut = (std::getenv("CUT") ? std::atof(std::getenv("CUT")) : 4.2) * (std::getenv("TSCALE") ? std::atof(std::getenv("TSCALE")) : 1.0);
  double t_ll = -1.0, t_back = -1.0;
  std::size_t next = 0;
  const auto lh = model.frameId("l_hand_dh_frame");
  (void)lh;
  control::OperatorInput in;
  for (int k = 0; k < 4500; ++k) {
    const double t = loop.time();
    in.clearEvents();
    in.velocity.setZero();
    if (k == 100) in.push({control::EventType::kSwitchMode, control::Mode::kWalking, -1});
    if (t > 1.0 && t < 1.0 + walk_time) in.velocity.x() = 0.15;
    const control::Mode m = loop.runtime().mode();
    if (t > 1.0 + walk_time + 2.0 && m == control::Mode::kWalking && t_ll < 0) {
      in.push({control::EventType::kSwitchMode, control::Mode::kLowLevel, -1});
    }
    if (m == control::Mode::kLowLevel && t_ll < 0) t_ll = t;
    const mocap::HumanSample* h = nullptr;
    const double lead = std::getenv("LEAD") ? std::atof(std::getenv("LEAD")) : 0.0;
    static mocap::HumanSample held;
    if (t_ll >= 0 && t_back < 0) {
      const double tr = t - t_ll - 0.5 - lead;
      if (tr < 0.0 && t - t_ll >= 0.5) {
        held = samples[0];
        held.t = tr;
        h = &held;
      }
      const double gript = (std::getenv("GRIPT") ? std::atof(std::getenv("GRIPT")) : 2.6) * tscale;
      static bool gripped = false;
      if (!gripped && tr >= gript) {
        in.push({control::EventType::kGrip, control::Mode::kStanding, -1, true});
        gripped = true;
      }
      while (tr >= 0 && next < samples.size() && samples[next].t <= tr && samples[next].t < cut) h = &samples[next++];
      if (tr > cut + 0.3) {
        in.push({control::EventType::kSwitchMode, control::Mode::kWalking, -1});
      }
    }
    if (m == control::Mode::kWalking && t_ll >= 0 && t_back < 0) t_back = t;
    if (t_back > 0 && t > t_back + 1.0 && t < t_back + 6.0) in.velocity.x() = -0.1;
    if (!loop.tick(in, h)) {
      std::printf("FELL at %.2f: %s\n", loop.time(), loop.statistics().fall_reason.c_str());
      break;
    }
    if (k % 25 == 0 && loop.runtime().mode() == control::Mode::kLowLevel) {
      const auto& sim = loop.simulator();
      std::vector<std::pair<double, int>> r;
      for (int j = 0; j < model.nj(); ++j) r.push_back({std::abs(sim.jointEfforts()[j]) / sim.effortLimit()[j], j});
      std::sort(r.rbegin(), r.rend());
      {
        const auto& refs = loop.runtime().references();
        const auto& c = loop.runtime().controller();
        const int li = c.taskIndex("left_hand"), ri = c.taskIndex("right_hand");
        std::printf("   TGT t %.2f L %.3f %.3f %.3f R %.3f %.3f %.3f\n", loop.time(), refs.tasks[li].position.x(),
                    refs.tasks[li].position.y(), refs.tasks[li].position.z(), refs.tasks[ri].position.x(),
                    refs.tasks[ri].position.y(), refs.tasks[ri].position.z());
      }
      std::printf("   EFF t %.2f", loop.time());
      for (int i = 0; i < 4; ++i) std::printf(" %s %.2f", model.jointNames()[r[i].second].c_str(), r[i].first);
      std::printf("\n");
    }
    if (k % 50 == 0 && loop.runtime().mode() == control::Mode::kLowLevel) {
      const auto& s = loop.sample();
      std::printf("   LL t %.2f com %.3f %.3f ref %.3f %.3f z %.3f/%.3f zmp %.3f %.3f ref %.3f %.3f retarget %.3f %.3f sat %d hold %d grip %.2f state %s lsole %.3f %.3f rsole %.3f %.3f base_change %.3f\n", s.walk.t, s.walk.com.x(), s.walk.com.y(), s.walk.com_ref.x(), s.walk.com_ref.y(), s.walk.com.z(), s.walk.com_ref.z(), s.walk.zmp.x(), s.walk.zmp.y(), s.walk.zmp_ref.x(), s.walk.zmp_ref.y(), s.low_level.com_retarget.x(), s.low_level.com_retarget.y(), s.low_level.stabilizer_saturated, s.low_level.holding, s.low_level.grip, retarget::toString(s.low_level.state), s.walk.sole_position[0].x(), s.walk.sole_position[0].y(), s.walk.sole_position[1].x(), s.walk.sole_position[1].y(), s.low_level.base_height_change);
    }
    if (k % 50 == 0 && std::getenv("AXES")) {
      const auto& sim = loop.simulator();
      for (const char* f : {"l_hand", "r_hand"}) {
        const Eigen::Isometry3d T = sim.framePose(f);
        // The collision box of the palm, from the URDF: centre and axes.
        const bool left = f[0] == 'l';
        Eigen::Isometry3d C = Eigen::Isometry3d::Identity();
        C.translation() = Eigen::Vector3d(left ? 0.0290605007 : -0.0290605007, -0.00280089076, 0.00690234099);
        C.linear() = (Eigen::AngleAxisd(left ? -0.0960845781 : -3.04550808, Eigen::Vector3d::UnitZ()) *
                      Eigen::AngleAxisd(-0.232157866, Eigen::Vector3d::UnitY()) *
                      Eigen::AngleAxisd(left ? -1.54862473 : 1.54862473, Eigen::Vector3d::UnitX())).toRotationMatrix();
        const Eigen::Isometry3d W = T * C;
        std::printf("   AX t %.2f %s centre %.3f %.3f %.3f  x(0.10) %.2f %.2f %.2f  y(0.06) %.2f %.2f %.2f  z(0.025) %.2f %.2f %.2f\n",
                    loop.time(), f, W.translation().x(), W.translation().y(), W.translation().z(), W.linear()(0, 0),
                    W.linear()(1, 0), W.linear()(2, 0), W.linear()(0, 1), W.linear()(1, 1), W.linear()(2, 1),
                    W.linear()(0, 2), W.linear()(1, 2), W.linear()(2, 2));
      }
    }
    const int every = std::getenv("EVERY") ? std::atoi(std::getenv("EVERY")) : 50;
    if (k % every == 0) {
      const auto& s = loop.sample();
      const auto& sim = loop.simulator();
      const Eigen::Vector3d L = sim.framePose("l_hand_dh_frame").translation();
      const Eigen::Vector3d R = sim.framePose("r_hand_dh_frame").translation();
      const Eigen::Vector3d B = sim.numObjects() > 1 ? Eigen::Vector3d(sim.objectPose(1).translation()) : Eigen::Vector3d(Eigen::Vector3d::Zero());
      std::printf("t %5.2f mode %-9s base %.3f %.3f %.3f L %.3f %.3f %.3f R %.3f %.3f %.3f dist %.3f box %.3f %.3f %.3f gf %.1f %.1f lf %.3f %.3f torq %.1f cop %.4f\n",
                  s.walk.t, control::toString(s.mode), s.walk.base_position.x(), s.walk.base_position.y(),
                  s.walk.base_position.z(), L.x(), L.y(), L.z(), R.x(), R.y(), R.z(), (L - R).norm(), B.x(), B.y(), B.z(),
                  sim.contacts().grasp_force.empty() ? 0.0 : sim.contacts().grasp_force[0],
                  sim.contacts().grasp_force.size() < 2 ? 0.0 : sim.contacts().grasp_force[1],
                  s.walk.sole_position[0].x(), s.walk.sole_position[1].x(), s.walk.torque_margin, s.walk.cop_margin);
    }
  }
  for (int i = 0; i < loop.runtime().switchCount(); ++i) {
    const auto& r = loop.runtime().switchRecord(i);
    std::printf("switch t %.2f %s -> %s %s %s\n", r.t, control::toString(r.from), control::toString(r.to),
                r.accepted ? "accepted" : "refused", control::toString(r.refusal));
  }
}

}  // namespace
}  // namespace locoman::sim
