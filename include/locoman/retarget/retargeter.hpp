#pragma once
/// \file
/// \brief Whole-body retargeting of human motion (mocap::HumanSample) to robot references: joint targets, Cartesian
/// targets of head, hands and feet, and a CoM ground reference, with the safety layer of an online teleoperation
/// mode. configure() allocates and may throw; step() is noexcept and allocation-free.
///
/// ## Joints
/// Each mapped robot joint j has a human value h_j = sum of signed MVN components (JointMap). Modes:
/// - delta (the paper's): q_j = q0_j + (h_j - h0_j), q0 the home posture, h0 latched at the first valid sample
///   after reset() and kept through timeouts (the operator's neutral posture; reset() re-latches);
/// - absolute: q_j = h_j;
/// - hybrid: delta except the joints listed in `absolute_joints` (default: the wrists), absolute.
/// Unmapped joints keep the home posture. Then, per joint: spike rejection (a jump above `spike_threshold` from
/// the last accepted value holds that value, counted; a jump that persists for `spike_max_hold` samples is
/// joined at `recovery_rate`), and clamping into the joint limits shrunk by `limit_margin` (counted).
///
/// ## Cartesian targets
/// Each retargeted vector runs from its chain's root to its end, as in the authors' retargeting
/// (inria-larsen/icub-teleoperation, retargetingThread.cpp): head from the waist w = (Pelvis + L5) / 2, hands from the
/// shoulders (MVN's Left/RightUpperArm origins), feet from the hips (Left/RightUpperLeg origins). The human vectors'
/// deltas from the first valid sample (with segment poses) after reset(), expressed in the operator's heading frame
/// (x forward = perpendicular to the line from the left to the right foot at the first sample, z up), are scaled by
/// the limb ratios. The targets stay relative to the robot's waist frame (world axes of the home posture, whose feet
/// face +x):
///     target_c = home(waist -> end_c) + [FK(q)(waist -> root_c) - home(waist -> root_c)] + s_c Delta d_H(root_c -> end_c)
/// where the bracket, the trunk part, is the forward kinematics (base at the home posture) of the joint targets q
/// sent with it, `limb_roots` the robot's root frames: the robot's shoulders go where its torso joints put them, and
/// target_c - FK(q)(waist -> end_c) is the chain's own disagreement (see docs/calibration.md for why the trunk part is
/// not a scaled human delta). `chain_origin: waist` keeps the earlier definition (every vector from the waist, no
/// trunk part). The waist height delta, scaled by `base_z`, is added to the home waist height.
///
/// ## CoM ground reference
/// With the human feet pL, pR and CoM c projected on the ground, d = pR - pL and n = (-d_y, d_x) / |d| (forward):
///     o = (c - pL)'d / |d|^2     (0 on the left foot, 1 on the right)
///     f = (c - pL)'n / |d|       (fore-aft, normalised by the same distance)
/// mapped between the robot's soles: c_R = pL_R + o d_R + f L_R n_R, with L_R the robot's sole distance at
/// its home posture (not the current |d_R|: once the robot spreads its feet, a fore-aft offset scaled by the
/// wider stance would put the CoM 1.4x further ahead of the ankles for the same human lean, which on iCub's
/// 20 cm foot-spread stance stopped a squat at the ankles' dorsiflexion limit). Its velocity is the finite difference
/// between samples (sample clock, seconds), low-passed with time constant `com_velocity_filter`.
///
/// ## Phases
/// kWaiting (after reset, holding the robot's posture) -> first valid sample -> kApproaching (min-jerk from the
/// posture at that moment to the moving target over `approach_duration`) -> kTracking. No valid sample for
/// `timeout` seconds (controller clock; the output holds meanwhile) -> kReturning (min-jerk to the home posture
/// over `return_duration`) -> kHome. New data in kReturning or kHome -> kApproaching from the current output.
/// Cartesian and CoM outputs blend in the same way between their home values (zero delta, the home CoM offset)
/// and the retargeted ones.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "locoman/mocap/human_motion.hpp"
#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/retarget/joint_map.hpp"

namespace locoman::retarget {

enum class JointMode { kDelta, kAbsolute, kHybrid };
/// \brief "delta", "absolute", "hybrid".
[[nodiscard]] const char* toString(JointMode m) noexcept;
[[nodiscard]] bool parseJointMode(const std::string& name, JointMode& out) noexcept;

/// \brief Robot / human limb-length ratios, one per retargeted chain, left and right apart. Defaults: the authors'
/// (doc/limbRatio.txt of their code: waist->head, shoulder->hand, hip->foot, world->waist height, from one static
/// measurement of one operator). `locoman calibrate` estimates them per operator (include/locoman/calibration/).
/// The vectors are those of ChainOrigin::kLimbRoot; with kWaist every vector starts at the waist.
struct LimbRatios {
  double head = 0.545;           ///< waist -> head vector
  double left_arm = 0.509;       ///< left shoulder -> left hand vector
  double right_arm = 0.509;      ///< right shoulder -> right hand vector
  double left_leg = 0.485;       ///< left hip -> left foot (sole) vector
  double right_leg = 0.485;      ///< right hip -> right foot (sole) vector
  double pelvis_height = 0.457;  ///< waist height
};

/// \brief Where the retargeted hand and foot vectors start: kLimbRoot (the authors': shoulders and hips, the head
/// from the waist) or kWaist (every vector from the waist; locoman's earlier definition).
enum class ChainOrigin { kLimbRoot, kWaist };
/// \brief "limb_root", "waist".
[[nodiscard]] const char* toString(ChainOrigin o) noexcept;
[[nodiscard]] bool parseChainOrigin(const std::string& name, ChainOrigin& out) noexcept;

/// \brief The robot frames at the roots of the limbs (ChainOrigin::kLimbRoot): frames fixed to the chest at the
/// shoulders and to the pelvis at the hips. Defaults: iCub's shoulder-pitch and hip-roll link frames (the hip's
/// lies on both hip axes).
struct LimbRoots {
  std::string left_arm = "l_shoulder_1";
  std::string right_arm = "r_shoulder_1";
  std::string left_leg = "l_hip_2";
  std::string right_leg = "r_hip_2";
};

struct SafetySettings {
  double limit_margin = 0.0;      ///< rad: targets are clamped into [lower + margin, upper - margin]
  double spike_threshold = 0.5;   ///< rad per sample
  int spike_max_hold = 10;        ///< samples a joint holds before a persistent jump is joined
  double recovery_rate = 1.0;     ///< rad/s at which a persistent jump is joined
  double timeout = 1.0;           ///< s without a valid sample before returning home
  double return_duration = 3.0;   ///< s, min-jerk to the home posture
  double approach_duration = 3.0; ///< s, min-jerk from the robot's posture when retargeting starts
};

struct RetargetSettings {
  JointMap joint_map;
  JointMode mode = JointMode::kDelta;
  /// Joints retargeted absolutely in hybrid mode (must be mapped).
  std::vector<std::string> absolute_joints = {"l_wrist_prosup", "l_wrist_pitch", "l_wrist_yaw",
                                              "r_wrist_prosup", "r_wrist_pitch", "r_wrist_yaw"};
  LimbRatios ratios;
  ChainOrigin chain_origin = ChainOrigin::kLimbRoot;
  LimbRoots limb_roots;  ///< read with kLimbRoot only
  SafetySettings safety;
  double com_velocity_filter = 0.05;  ///< s, first-order filter time constant (0: none)
  /// \brief Throws std::invalid_argument naming the field, the expected and the actual value.
  void validate() const;
};

enum class RetargetState { kWaiting, kApproaching, kTracking, kReturning, kHome };
[[nodiscard]] const char* toString(RetargetState s) noexcept;

/// \brief One control tick. `sample` is a new sample, or nullptr when none arrived since the last tick.
struct RetargetInput {
  double t = 0.0;  ///< s, controller clock (monotonic)
  const mocap::HumanSample* sample = nullptr;
  Eigen::Vector2d left_sole = Eigen::Vector2d::Zero();   ///< robot l_sole, world x y (m): CoM mapping
  Eigen::Vector2d right_sole = Eigen::Vector2d::Zero();  ///< robot r_sole
};

struct RetargetOutput {
  Eigen::VectorXd q;  ///< nj joint targets (rad), configuration order; sized by Retargeter::makeOutput()
  RetargetState state = RetargetState::kWaiting;
  double blend = 0.0;  ///< weight of the retargeted references (0 hold/home, 1 tracking)
  bool fresh_sample = false;  ///< a valid sample was used this tick

  bool has_cartesian = false;  ///< the Cartesian targets below are valid (the samples have segment poses)
  /// Targets relative to the robot waist frame, world axes of the home posture (m).
  Eigen::Vector3d head = Eigen::Vector3d::Zero();
  Eigen::Vector3d left_hand = Eigen::Vector3d::Zero();
  Eigen::Vector3d right_hand = Eigen::Vector3d::Zero();
  Eigen::Vector3d left_foot = Eigen::Vector3d::Zero();
  Eigen::Vector3d right_foot = Eigen::Vector3d::Zero();
  double base_height = 0.0;  ///< waist height above the soles (m)

  bool has_com = false;  ///< the CoM reference below is valid (the samples have a CoM and feet)
  Eigen::Vector2d com_offset = Eigen::Vector2d::Zero();  ///< (o, f) as mapped (blended)
  Eigen::Vector2d com = Eigen::Vector2d::Zero();           ///< world x y (m)
  Eigen::Vector2d com_velocity = Eigen::Vector2d::Zero();  ///< m/s
};

struct RetargetCounters {
  long ticks = 0;
  long samples = 0;          ///< valid samples used
  long invalid_samples = 0;  ///< rejected samples (no joint angles, non-finite values)
  long spikes = 0;           ///< joint values held by the spike rejection
  long clamped = 0;          ///< joint targets clamped into the limits
  long timeouts = 0;         ///< returns to home after a data timeout
};

/// \brief (o, f) of a ground point c between the feet pL and pR (see the file comment). Returns false (offset
/// unchanged) when the feet coincide or the data are not finite.
[[nodiscard]] bool comGroundOffset(const Eigen::Vector2d& com, const Eigen::Vector2d& left,
                                   const Eigen::Vector2d& right, Eigen::Vector2d& offset) noexcept;
/// \brief The ground point of offset (o, f) between the feet: the inverse of comGroundOffset(). The fore-aft
/// offset f is scaled by `fore_aft_length` (m) when it is positive, by the feet's distance |pR - pL| otherwise.
[[nodiscard]] Eigen::Vector2d comFromGroundOffset(const Eigen::Vector2d& offset, const Eigen::Vector2d& left,
                                                  const Eigen::Vector2d& right, double fore_aft_length = 0.0) noexcept;
/// \brief Min-jerk profile 10 s^3 - 15 s^4 + 6 s^5 of s clamped to [0, 1].
[[nodiscard]] double minimumJerk(double s) noexcept;

class Retargeter {
 public:
  /// \brief Resolves the map against the model, and computes the home references from `q_home` (nq): home joint
  /// posture, frame vectors from the waist, waist height above the soles, home CoM offset. Throws
  /// std::invalid_argument (bad settings, duplicated joints, q_home size) or UnknownNameError (names). With
  /// ChainOrigin::kLimbRoot the retargeter keeps a pointer to `model` (the trunk part's forward kinematics): the
  /// model must outlive the retargeter.
  void configure(const RetargetSettings& settings, const model::RobotModel& model,
                 const model::RobotFrames& frames, const Eigen::VectorXd& q_home);

  /// \brief Starts afresh from the robot's current joint posture (nj): kWaiting, the human reference unlatched.
  /// Returns false (and does nothing) for a wrong size or non-finite values. Allocation-free.
  bool reset(const Eigen::Ref<const Eigen::VectorXd>& q_current) noexcept;

  /// \brief One tick. `output` must come from makeOutput() (else nothing is written).
  void step(const RetargetInput& input, RetargetOutput& output) noexcept;

  [[nodiscard]] RetargetOutput makeOutput() const;
  [[nodiscard]] const RetargetCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const RetargetSettings& settings() const noexcept { return settings_; }
  [[nodiscard]] RetargetState state() const noexcept { return state_; }
  [[nodiscard]] const Eigen::VectorXd& homePosture() const noexcept { return q_home_; }  ///< nj
  /// \brief Per-joint spike counts (nj, configuration order).
  [[nodiscard]] const std::vector<long>& spikeCounts() const noexcept { return spike_counts_; }
  /// \brief The home CoM offset (o, f) of the robot.
  [[nodiscard]] const Eigen::Vector2d& homeComOffset() const noexcept { return home_com_offset_; }
  /// \brief The distance between the robot's soles at the home posture (m): the fore-aft length of the CoM map.
  [[nodiscard]] double homeSoleDistance() const noexcept { return home_sole_distance_; }
  /// \brief The home waist height above the soles (m): RetargetOutput::base_height without a retargeted change.
  [[nodiscard]] double homeBaseHeight() const noexcept { return home_base_height_; }
  /// \brief The last sample's unscaled human deltas Delta d_H(root_c -> end_c) (m, heading frame), in the order head,
  /// left hand, right hand, left foot, right foot, and of the waist height (m): what the ratios scale (calibration).
  [[nodiscard]] const std::array<Eigen::Vector3d, 5>& humanDeltas() const noexcept { return human_delta_; }
  [[nodiscard]] double humanBaseDelta() const noexcept { return human_base_delta_; }

 private:
  struct Entry {
    int robot = 0;  // configuration index
    std::vector<JointTerm> terms;
    bool absolute = false;
  };
  enum Vec { kHead = 0, kLeftHand, kRightHand, kLeftFoot, kRightFoot, kNumVec };

  bool validSample(const mocap::HumanSample& s) const noexcept;
  void useSample(double t, const mocap::HumanSample& s) noexcept;
  void startPhase(RetargetState state, double t) noexcept;

  RetargetSettings settings_;
  int nj_ = 0;
  std::vector<Entry> entries_;
  std::vector<bool> mapped_;  // per robot joint
  Eigen::VectorXd lower_, upper_;  // limits shrunk by the margin
  Eigen::VectorXd q_home_;         // nj
  std::array<Eigen::Vector3d, kNumVec> home_vec_{};
  std::array<double, kNumVec> ratio_{};
  double home_base_height_ = 0.0;
  // Chain roots: human segment per vector (kNumSegments: the waist), robot frame (-1: the waist, no trunk part).
  std::array<int, kNumVec> human_root_{};
  std::array<model::FrameId, kNumVec> robot_root_{};
  std::array<Eigen::Vector3d, kNumVec> home_root_{};  // home waist -> root
  const model::RobotModel* model_ = nullptr;          // the trunk part's forward kinematics (kLimbRoot)
  model::KinematicsData kin_;
  Eigen::VectorXd q_fk_, v_fk_;  // nq (base at home), nv (zero)
  model::FrameId waist_frame_ = -1;
  bool trunk_part_ = false;
  Eigen::Vector2d home_com_offset_ = Eigen::Vector2d::Zero();
  double home_sole_distance_ = 0.0;

  // State.
  RetargetState state_ = RetargetState::kWaiting;
  double phase_t0_ = 0.0;
  double blend_ = 0.0;
  double return_blend0_ = 0.0;  // blend when the return started
  double last_tick_t_ = 0.0;
  bool has_last_tick_ = false;
  double last_data_t_ = 0.0;
  bool latched_ = false;
  Eigen::VectorXd human0_;     // per entry: h0
  Eigen::VectorXd accepted_;   // per entry: last accepted robot value (before clamping)
  std::vector<int> hold_count_;
  std::vector<long> spike_counts_;
  double last_sample_t_ = 0.0;
  Eigen::VectorXd target_;     // nj, clamped
  Eigen::VectorXd q_out_;      // nj, last output
  Eigen::VectorXd q_start_;    // nj, start of the current phase

  bool cartesian_latched_ = false;
  Eigen::Matrix3d heading_R_ = Eigen::Matrix3d::Identity();  // heading frame <- mocap world
  std::array<Eigen::Vector3d, kNumVec> human0_vec_{};
  double human0_waist_z_ = 0.0;
  std::array<Eigen::Vector3d, kNumVec> delta_{};  // trunk part + scaled human delta, robot axes
  std::array<Eigen::Vector3d, kNumVec> human_delta_{};  // unscaled, heading frame
  double base_delta_ = 0.0;
  double human_base_delta_ = 0.0;
  bool has_cartesian_ = false;

  bool has_com_ = false;
  Eigen::Vector2d com_offset_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d last_com_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d com_velocity_ = Eigen::Vector2d::Zero();
  double last_com_t_ = 0.0;
  bool has_last_com_ = false;

  RetargetCounters counters_;
};

}  // namespace locoman::retarget
