#pragma once
/// \file
/// \brief TrajectoryPlayer: replays a pre-optimised trajectory folder for the online controller.
///
/// Lifecycle (structure, then values):
///   - `load(folder, settings)` (setup: allocates, throws locoman::ParseError with file:line for a bad file):
///     reads trajectory.csv, builds the clamped cubic splines of the configuration, CoM and swing soles, and
///     resamples every channel at the control period `settings.dt` into tables.
///   - `start(ramp)` (noexcept, allocation-free): playback time 0. For `ramp.duration` seconds the reference moves
///     from the given current state (q, CoM, soles) to the trajectory's first sample by a min-jerk blend
///     (s = 10u^3 - 15u^4 + 6u^5), then the trajectory plays. With `ramp.align` the whole trajectory is moved in the
///     ground plane (x, y, yaw) so that its initial feet lie on the current ones (a replay after walking).
///   - `step()` (noexcept, allocation-free): the reference at the current tick (t = n dt, n = 0, 1, ...), then the
///     next tick. `sample(t, out)`: the reference at any t since start() (linear between the resampled tables).
///
/// Contacts and phase are those of the knot at or before the time (a foot lifts off at the first knot of its swing
/// and touches down at the first knot of the next double support). A foot in contact holds the sole pose of its
/// contact's first knot exactly; a swinging sole follows the clamped spline through its swing knots (from the last
/// contact knot to the touch-down knot, zero velocity at both). Forces and ZMP are linear between knots. After the
/// end the last sample is held (`finished`). This library links neither DART nor Ipopt nor NLopt.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/trajectory/trajectory.hpp"

namespace locoman::trajectory {

struct PlayerSettings {
  double dt = 0.01;  ///< s, the control period the tables are resampled at
  void validate() const;  ///< throws std::invalid_argument
};

/// \brief The state the playback starts from.
struct RampIn {
  Eigen::VectorXd q;                                        ///< current configuration (nq)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();            ///< current CoM (world, m)
  Eigen::Isometry3d world_T_left = Eigen::Isometry3d::Identity();   ///< current left sole
  Eigen::Isometry3d world_T_right = Eigen::Isometry3d::Identity();  ///< current right sole
  double duration = 2.0;                                    ///< s, >= 0 (0: start on the trajectory)
  bool align = true;                                        ///< move the trajectory onto the current feet
};

/// \brief The reference at one time. Sizes are fixed by TrajectoryPlayer::makeReference().
struct Reference {
  double t = 0.0;                 ///< s since start()
  double trajectory_time = 0.0;   ///< s into the trajectory (0 during the ramp, clamped at its end)
  bool ramping = false;           ///< in the ramp-in
  bool finished = false;          ///< past the trajectory's end (the last sample is held)
  int phase = 0;                  ///< index into the trajectory's phases; -1 during the ramp-in
  std::string_view phase_name;    ///< "ramp_in" during the ramp-in (views the player's storage)
  Eigen::VectorXd q;              ///< nq
  Eigen::VectorXd v;              ///< nv (world-aligned base velocity, joint velocities)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Vector3d com_velocity = Eigen::Vector3d::Zero();
  Eigen::Isometry3d world_T_sole[2] = {Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()};  ///< left, right
  Eigen::Vector3d sole_linear_velocity[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d sole_angular_velocity[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  bool contact[2] = {true, true};  ///< feet in contact (left, right)
  bool seat_contact = false;
  Eigen::VectorXd forces;          ///< 3 P, world (the header's contact points, in order)
  Eigen::Vector2d zmp = Eigen::Vector2d::Zero();
};

class TrajectoryPlayer {
 public:
  /// \brief Reads `folder`/trajectory.csv and resamples it. Throws ParseError (file:line) or
  /// std::invalid_argument (settings).
  void load(const std::string& folder, const PlayerSettings& settings);
  /// \brief The same from a trajectory in memory.
  void load(const Trajectory& trajectory, const PlayerSettings& settings);
  /// \brief Throws std::invalid_argument unless the trajectory's joints are `joints` in this order.
  void requireJoints(const std::vector<std::string>& joints) const;

  /// \brief A reference with every vector sized (allocates; call at setup).
  [[nodiscard]] Reference makeReference() const;
  /// \brief Starts the playback. False (and nothing changes) when ramp.q has the wrong size or a value is not
  /// finite, or the duration is negative. Allocation-free.
  bool start(const RampIn& ramp) noexcept;
  /// \brief The reference at the current tick, then advances one tick. Allocation-free.
  const Reference& step() noexcept;
  /// \brief The reference at t (s since start()). Allocation-free; `out` from makeReference().
  void sample(double t, Reference& out) const noexcept;

  [[nodiscard]] bool loaded() const noexcept { return loaded_; }
  [[nodiscard]] bool started() const noexcept { return started_; }
  [[nodiscard]] double dt() const noexcept { return settings_.dt; }
  /// \brief The trajectory's duration (s, without the ramp).
  [[nodiscard]] double trajectoryDuration() const noexcept { return duration_; }
  /// \brief Ramp plus trajectory (s).
  [[nodiscard]] double totalDuration() const noexcept { return ramp_duration_ + duration_; }
  [[nodiscard]] const Trajectory& trajectory() const noexcept { return trajectory_; }
  /// \brief The planar alignment applied by start() (identity without ramp.align).
  [[nodiscard]] const Eigen::Isometry3d& alignment() const noexcept { return align_; }
  [[nodiscard]] int numSamples() const noexcept { return static_cast<int>(table_t_.size()); }

 private:
  void resample();
  void tableSample(double tau, Reference& out) const noexcept;

  PlayerSettings settings_;
  Trajectory trajectory_;
  bool loaded_ = false, started_ = false;
  double duration_ = 0.0;
  // Tables at the control period (one column per sample).
  Eigen::VectorXd table_t_;
  Eigen::MatrixXd tq_, tv_, tcom_, tcomv_, tzmp_, tforces_;
  Eigen::MatrixXd tsole_[2];  // 13 x S: position, quaternion x y z w, linear velocity, angular velocity
  std::vector<int> tphase_;
  std::vector<std::array<bool, 3>> tcontact_;
  // Playback state.
  RampIn ramp_;
  double ramp_duration_ = 0.0;
  Eigen::Isometry3d align_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d ramp_sole_[2];
  Reference start_ref_;  // the trajectory's first sample, aligned
  Reference current_;
  long tick_ = 0;
  std::string ramp_name_ = "ramp_in";
};

}  // namespace locoman::trajectory
