#pragma once
/// \file
/// \brief Sensing and estimation in a closed loop (ClosedLoop): the settings, and what it reports of its state
/// estimator against the simulator's truth (summaries, sim.csv).

#include <ostream>

#include "locoman/estimation/estimator.hpp"
#include "locoman/estimation/sensors.hpp"

namespace locoman::sim {

/// \brief Sensing and estimation in the loop: the simulated sensors are sampled after every physics step from DART's
/// state, the floating-base estimator (estimation::FloatingBaseEstimator) steps at each IMU sample, and its errors
/// against DART's truth are logged.
struct LoopEstimationSettings {
  bool enabled = true;    ///< simulate the sensors and run the estimator (logged); false: neither
  /// The controllers read the estimate (base pose and twist from the filter, joints from the encoders, foot
  /// contacts from the F/T sensors with hysteresis) instead of DART's exact state.
  bool feedback = false;
  /// With feedback: the estimate carried from its IMU sample's time to the newest encoder sample's
  /// (estimation::FloatingBaseEstimator::propagate); false: the filter's state as of its last IMU sample (a
  /// latency late) with the joints of that time.
  bool compensate_latency = true;
  /// The estimator's contact decisions at every force-torque sample (1 kHz); false (default): at its IMU samples
  /// only. Measured on walk.yaml's 3 m walk on the measured state: joints at their bound in 11.2 % of the ticks with
  /// true, under 2 % with false.
  bool contacts_at_force_rate = false;
  /// s: with compensate_latency, the joints the controllers read are an observer's: the last velocity command
  /// integrated over the tick and pulled towards the encoders' positions with this time constant; 0: the encoders'
  /// positions as they are.
  double joint_filter = 0.2;
  /// With joint_filter: the joint velocities the controllers read are the observer's; false: the encoders'.
  bool observer_velocity = true;
  /// With feedback: the servos close their position loop on the encoders' reading
  /// (SimulatorSettings::servo_encoder_resolution set to the encoders' resolution), as iCub's boards do on its
  /// joint encoders; false: on the exact joint position (the reference is then the quantised reading and the
  /// stance legs fight over the half-count offsets).
  bool servo_on_encoders = false;
  /// rad: a biased estimator, for control cases: with feedback, the base orientation the controllers read is the
  /// estimate tilted by this roll (about world x) and then pitch (about world y); zero: unbiased.
  Eigen::Vector2d tilt_bias = Eigen::Vector2d::Zero();
  estimation::SensorSettings sensors;
  estimation::EstimatorSettings estimator;  ///< sole frames and gravity are taken from the robot and the simulator
};

/// \brief The estimator against the truth over a run (m, m/s, rad; zero when estimation is off).
struct EstimationStatistics {
  bool enabled = false, feedback = false;
  double base_rms_error = 0.0, base_max_error = 0.0;   ///< m, 3D base position
  double base_final_error = 0.0;                       ///< m, 3D, at the end
  double base_xy_final_error = 0.0;                    ///< m, in the ground plane, at the end
  double path_length = 0.0;                            ///< m, the true base's path in the ground plane
  double drift_per_metre = 0.0;                        ///< base_xy_final_error / path_length (0 below 0.1 m walked)
  double base_velocity_rms_error = 0.0;                ///< m/s, 3D
  double com_rms_error = 0.0, com_max_error = 0.0;     ///< m, 3D
  double com_velocity_rms_error = 0.0;                 ///< m/s, 3D
  double tilt_max_error = 0.0;                         ///< rad, roll and pitch (the angle between the z axes)
  double yaw_final_error = 0.0;                        ///< rad
  long contact_mismatch_ticks = 0;  ///< ticks whose detected contacts differ from the simulator's
  long resets = 0, rejected = 0;    ///< estimator fallbacks, gated measurements
};

/// \brief The summary.txt lines (`est_...: value`), nothing when estimation is off.
inline void writeEstimationSummary(std::ostream& o, const EstimationStatistics& e) {
  if (!e.enabled) return;
  o << "estimator_feedback: " << (e.feedback ? "yes" : "no") << "\n"
    << "est_base_rms_error_m: " << e.base_rms_error << "\n"
    << "est_base_max_error_m: " << e.base_max_error << "\n"
    << "est_base_final_error_m: " << e.base_final_error << "\n"
    << "est_base_xy_final_error_m: " << e.base_xy_final_error << "\n"
    << "est_path_length_m: " << e.path_length << "\n"
    << "est_drift_per_metre: " << e.drift_per_metre << "\n"
    << "est_base_velocity_rms_error_m_s: " << e.base_velocity_rms_error << "\n"
    << "est_com_rms_error_m: " << e.com_rms_error << "\n"
    << "est_com_max_error_m: " << e.com_max_error << "\n"
    << "est_com_velocity_rms_error_m_s: " << e.com_velocity_rms_error << "\n"
    << "est_tilt_max_error_rad: " << e.tilt_max_error << "\n"
    << "est_yaw_final_error_rad: " << e.yaw_final_error << "\n"
    << "est_contact_mismatch_ticks: " << e.contact_mismatch_ticks << "\n"
    << "est_resets: " << e.resets << "\n"
    << "est_rejected_measurements: " << e.rejected << "\n";
}

}  // namespace locoman::sim
