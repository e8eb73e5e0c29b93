#pragma once
// Shared setup of the calibration tests: the iCub robot, the retargeting and calibration configurations, the
// shipped recordings, the MVN skeleton fitted from a real recording.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "locoman/calibration/calibration.hpp"
#include "locoman/calibration/mvn_skeleton.hpp"
#include "locoman/calibration/synthetic.hpp"
#include "locoman/io/calibration_config.hpp"
#include "locoman/io/retarget_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "test_paths.hpp"

namespace locoman::calibration::testing {

struct IcubCalibration {
  std::unique_ptr<io::Robot> robot;
  io::RetargetConfig retarget;
  io::CalibrationConfig config;
  CalibrationRobot calibration_robot() const {
    CalibrationRobot r;
    r.model = robot->model.get();
    r.frames = robot->description.frames;
    r.q_home = robot->description.home->q;
    r.retarget = retarget.settings;
    return r;
  }
};

inline const IcubCalibration& icub() {
  static const IcubCalibration* c = [] {
    auto* x = new IcubCalibration;
    x->config = io::loadCalibrationConfig(locoman::testing::sourcePath("problems/icub/calibration.yaml"));
    x->robot = std::make_unique<io::Robot>(io::loadRobot(x->config.robot_file));
    x->retarget = io::loadRetargetConfig(x->config.retargeting_file, *x->robot->model);
    return x;
  }();
  return *c;
}

inline std::string recordingPath(const std::string& name) {
  return locoman::testing::sourcePath("data/xsens_recordings/" + name);
}

inline const std::vector<mocap::HumanSample>& recording(const std::string& name) {
  static std::map<std::string, std::vector<mocap::HumanSample>>* cache = new std::map<std::string, std::vector<mocap::HumanSample>>;
  auto it = cache->find(name);
  if (it == cache->end()) it = cache->emplace(name, mocap::readRecording(recordingPath(name)).samples).first;
  return it->second;
}

/// The MVN model of the authors' operator, fitted from Tbottle (streams aligned by timestamp).
inline const MvnSkeleton& sourceSkeleton() {
  static const MvnSkeleton* s = new MvnSkeleton(fitMvnSkeleton(recording("Tbottle")));
  return *s;
}

/// The free motion's sources: the shared recordings' joint angles and pelvis attitude.
inline std::vector<std::vector<mocap::HumanSample>> motionSources() {
  return {recording("N-squat"), recording("Nupperbody"), recording("Ntorso"), recording("Tbottle"),
          recording("N-shift"), recording("N-box")};
}

/// The calibration protocol on a synthetic operator: it starts in the robot's home posture (as the authors asked
/// their operators; the joint map's components set from iCub's home joints), holds an N-pose, a T-pose, then moves
/// through the shared recordings' joint-angle changes plus the multi-sine excitation for `duration` s, N-pose
/// again; the pelvis stays upright and the joints the map does not use stay still (the calibration's model then
/// holds up to the joint map's own disagreement: see docs/calibration.md).
inline SyntheticMotion protocolMotion(std::uint64_t seed, double duration, double rate = 100.0) {
  const auto& ic = icub();
  SyntheticMotion m;
  m.rate = rate;
  m.duration = duration;
  m.seed = seed;
  m.npose = 2.0;
  m.tpose = 2.0;
  m.reference = referencePoseFromRobot(ic.retarget.settings.joint_map, ic.robot->model->jointNames(),
                                       ic.robot->description.home->q.tail(ic.robot->model->nj()),
                                       recording("N-squat").front().joint_angles);
  m.moving = mappedComponents(ic.retarget.settings.joint_map);
  m.pelvis_attitude = false;
  return m;
}

/// The corruption: 1 cm and 1 degree noise, 2 % outlier frames (bursts of +-10 cm), 2 degrees/min of
/// heading drift (sign by seed), two 1 s dropouts.
inline SyntheticCorruption protocolCorruption(std::uint64_t seed) {
  SyntheticCorruption c;
  c.seed = seed;
  c.position_noise = 0.01;
  c.orientation_noise = 1.0 * 3.14159265358979323846 / 180.0;
  c.joint_angle_noise = 1.0 * 3.14159265358979323846 / 180.0;
  c.outlier_share = 0.02;
  c.outlier_magnitude = 0.10;
  c.heading_drift = (seed % 2 == 0 ? 1.0 : -1.0) * 2.0 * 3.14159265358979323846 / 180.0 / 60.0;
  c.dropouts = 2;
  return c;
}

}  // namespace locoman::calibration::testing
