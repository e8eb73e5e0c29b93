#pragma once
/// \file
/// \brief A DART physics world for a locoman robot: a ground plane, the robot with a free floating base, contacts
/// on its collision shapes, and joints driven by position servos within the URDF effort limits.
///
/// Servos. Every joint but those of implicit_pd_joints tracks v = v_ff + servo_position_gain (q_ref - q), lagged by
/// servo_velocity_lag (the motor's velocity loop), within its velocity limit; three drives (JointDrive;
/// "contact_chains"):
/// - A joint of a chain that the ground closes (from the floating base to a foot that touches the ground, until the
///   foot has been without contact for 5 ms, or that comes down within servo_engage_height of it) is a velocity servo
///   solved by DART's constraint solver together with the contacts (Joint::SERVO), force-bounded by its effort
///   limit, so its stiffness holds while the foot is loaded.
///   DART's implicit joint spring-damper is not seen by the contact LCP: measured on iCub standing, a knee delivered
///   9.4 N m where its spring was deflected by 20.7 N m, and a stance ankle roll in single support 14 N m where its
///   spring was deflected by 205 N m (the robot rolled over its stance foot).
/// - Every other joint (a leg whose foot is in the air, the arms, the neck) is driven by DART's kinematic VELOCITY
///   actuator: exact tracking, rigid for the contact solver, no row in the contact problem (every servo row costs
///   one impulse propagation through the skeleton per step), efforts from the inverse dynamics of the step's motion
///   at the new state plus the joint damping d qdot (the subtree of such a joint has no contact). One that needed
///   more than its effort limit (found after the step, so the limit is exceeded for that one step, and reported: a
///   knee asked for a 0.4 rad jump in the air reported 345 N m for its 37) is a bounded constraint servo until it
///   needs less than 90 % of the limit.
/// - The joints of implicit_pd_joints keep DART's implicit spring-damper (kp = effort limit /
///   servo_full_effort_error, kd = kp servo_time_constant, a constant torque at the limit where it saturates); their
///   reported efforts are the spring's deflection torque, not exactly what DART applies (iCub standing: torso pitch
///   5.7 N m reported for a static 2.3 N m). iCub keeps its torso so: velocity-driven, it makes the whole upper body
///   rigid for the contact problem, and since DART's constraint mixing is relative to a row's diagonal, the
///   double-support chain of the two servoed legs becomes stiffer (the first weight shift of a walk: 38 N of
///   internal force on the feet instead of < 15 N, a foot unloaded).
/// "bounded" drives every joint with bounded effort: the feet's chains are constraint servos throughout, a grasp
/// chain while an object closes it, every other joint (arms, neck, torso) implicit PD saturated at its effort limit
/// (stable and row-free in the air, where such a joint carries only its own subtree); no joint is kinematic (iCub:
/// 12 s of walking 1.3x the CPU time of "contact_chains", docs/plant.md).
/// "foot_chains" keeps the chains' joints constraint servos throughout (about 20 % slower on iCub), "all" makes
/// every joint a constraint servo (exact efforts; about 3x slower), "implicit_pd" every joint implicit PD (the old
/// model). Where a joint reaches a position or velocity limit, DART's limit row replaces the servo row and its
/// impulse is unbounded: the reported effort then includes the joint stop's torque and may exceed the effort limit;
/// a velocity-driven joint's command keeps it inside its position range.
///
/// Contacts. The constraint solver collides the feet's shapes with the ground (a box whose top face is z = 0); the
/// other links' shapes are only checked against that plane, from their geometry (exact for boxes, spheres,
/// cylinders, capsules and ellipsoids; other shapes by their bounding box): a touch is reported
/// (ContactState::other_contact, a fall for the closed loops) but the ground does not push back on them.
///
/// The robot is DART's skeleton of the URDF with every fixed joint merged into its parent (one body per movable
/// joint, masses, centres of mass, inertias and collision shapes combined exactly), so the dynamics runs on
/// 33 bodies instead of iCub's 213. States use locoman's conventions (model/robot_model.hpp):
/// q = [p_base (m), quaternion xyzw, joints (rad)], v = [v_base (world, m/s), omega_base (world, rad/s), qdot].

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "locoman/model/robot_model.hpp"

namespace locoman::sim {

/// \brief A box in the world: a free rigid body (mass > 0; gravity acts on it) or fixed in the world (mass 0: a
/// stand, a table). Its shape collides with the ground, the other objects and the robot's grasp links.
struct SceneBox {
  std::string name;
  Eigen::Vector3d size = Eigen::Vector3d::Constant(0.1);          ///< m, along its x, y, z
  double mass = 0.0;                                              ///< kg; 0: fixed
  Eigen::Isometry3d world_T_box = Eigen::Isometry3d::Identity();  ///< the initial pose of its centre
  double friction = 1.0;                                          ///< Coulomb coefficient of its faces
};

/// \brief A sphere fixed to a robot link that collides with the objects (SimulatorSettings::contact_spheres): a point
/// contact of a trajectory (the seat points of a sit-to-stand) made a shape. FCL's cylinder-box test misses a
/// cylinder lying on a box face until it has sunk in by millimetres (iCub's hip cylinders seated: no contact at
/// 0.2 mm above the seat, none until the hips had dropped 17 mm), a sphere-box test is exact.
struct ContactSphere {
  std::string link;                                  ///< URDF link; it is made a grasp link (grasp_links)
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< m, in the link's frame
  double radius = 0.01;                              ///< m, > 0
};

/// \brief The plant's departure from the controller's model (robustness studies): the simulated robot is the URDF's
/// with these changes, the controller keeps the URDF's.
struct ModelMismatch {
  /// Each rigid segment's (a moving link with the links fixed to it) mass and rotational inertia scaled by 1 + u,
  /// u drawn uniformly in [-link_mass_spread, link_mass_spread] (std::mt19937 of `seed`, segments in the URDF's
  /// order); in [0, 0.5].
  double link_mass_spread = 0.0;
  std::uint32_t seed = 1;
  /// m, in the base frame: every segment's centre of mass moved by this vector as seen from the base at the zero
  /// configuration, so the whole-body CoM moves by it there (within a few percent at a bent-knee posture); each
  /// component in [-0.05, 0.05].
  Eigen::Vector3d com_offset = Eigen::Vector3d::Zero();
  /// Each segment's centre of mass, in the segment's frame (from its joint's origin), scaled component by component
  /// by 1 + u, u drawn uniformly in [-link_com_spread, link_com_spread] (the same generator, after the segment's
  /// mass draw); in [0, 0.5]. A 10 % spread moves iCub's whole-body CoM by a few millimetres, each link's by up to
  /// 10 % of its distance to its joint.
  double link_com_spread = 0.0;
  [[nodiscard]] bool none() const noexcept {
    return link_mass_spread == 0.0 && link_com_spread == 0.0 && com_offset.isZero(0.0);
  }
};

/// \brief A push: a constant force (N, world frame) on the floating base's centre of mass for `duration` s from
/// `start` (simulated time, s), applied in every physics step that begins in [start, start + duration); its impulse is
/// force * duration (N s) up to one physics step's rounding.
struct Push {
  double start = 0.0;                                ///< s
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   ///< N, world frame
  double duration = 0.1;                             ///< s, > 0
};

/// \brief Parses "T:FX,FY,FZ:D" (start s, force N world frame, duration s) into a Push; throws std::invalid_argument
/// saying what was expected and what was found (a non-finite number, a missing field, D <= 0, T < 0).
[[nodiscard]] Push parsePush(const std::string& text);

/// \brief The disturbances and faults of a run: the plant's (pushes begun, the impulse delivered; Simulator) and the
/// closed loop's (ClosedLoop: ticks with the operator's input device lost, joint commands that were not finite).
struct Disturbances {
  int pushes = 0;               ///< pushes begun
  double push_impulse = 0.0;    ///< N s, the norm of each push's delivered impulse, summed
  long input_lost_ticks = 0;    ///< control ticks whose operator input reported the device lost
  long nonfinite_commands = 0;  ///< control ticks whose joint references were not finite (the servos kept theirs)
};

struct SimulatorSettings {
  double time_step = 0.001;             ///< s, physics step
  double gravity = 9.81;                ///< m/s^2
  double friction = 1.0;                ///< Coulomb coefficient, robot shapes and ground
  /// The robot's sole frames (x forward, z up; the robot specification's frames.left_sole / right_sole): the bodies
  /// they belong to are the feet (their contacts are foot contacts, their chains to the base the contact chains).
  std::string left_sole_frame;
  std::string right_sole_frame;
  double contact_force_threshold = 10.0;   ///< N: a foot is in contact above this normal force
  double default_effort_limit = 40.0;      ///< N m for joints whose URDF gives none
  double default_velocity_limit = 3.0;     ///< rad/s for joints whose URDF gives none
  /// How the joints are driven (see the file comment): "contact_chains" (the joints from the floating base to a
  /// foot: constraint servos while the foot touches the ground, velocity-driven while it is in the air; the others
  /// velocity-driven but implicit_pd_joints), "foot_chains" (the feet's chains always constraint servos), "all"
  /// (every joint a constraint servo), or "implicit_pd" (every joint implicit PD; not stiff inside the contact
  /// chains), or "bounded" (every joint effort-bounded: the feet's chains constraint servos, grasp chains while
  /// closed, the others implicit PD saturated at their limits; needs servo_saturation).
  std::string servo = "contact_chains";
  /// "contact_chains" and "foot_chains": joints off the feet's chains kept implicit PD instead of velocity-driven
  /// (names of the robot's joints; iCub: the torso, see the file comment).
  std::vector<std::string> implicit_pd_joints;
  /// 1/s: constraint servos and velocity-driven joints, v = v_ff + gain (q_ref - q); gain * time_step <= 1.
  double servo_position_gain = 100.0;
  /// s: constraint servos and velocity-driven joints, the velocity command reaches the joint through a first-order
  /// lag of this time constant (the motor's velocity loop; with 100/s position gain, damping 0.71); 0: none (every
  /// step of the controller's velocity is an impulse, and the stance leg's servos hit their effort bound in 16 % of
  /// the walking ticks).
  double servo_velocity_lag = 0.005;
  /// rad per count: the servos close their position loop on the joint encoder's reading, the position quantised to
  /// this resolution (nearest count), as a robot's motor boards do (iCub's leg boards: the joint-side 12-bit AEA,
  /// 2 pi / 4096; robotology/robots-configuration, iCubGenova04 left_leg-eb6-j0_3-mc_service.xml ENCODER1); 0: on
  /// the exact position. ClosedLoop sets it to the encoders' resolution when the controllers read the estimate, so
  /// that the reference they send (the measured joints) and the servos' feedback are the same reading: with
  /// servos on the exact position, the encoders' half-count offsets of the two stance legs became internal force
  /// in the closed double-support chain (docs/estimation.md).
  double servo_encoder_resolution = 0.0;
  /// DART's constraint force mixing of joint constraints (servo and limit rows; relative to the row's diagonal):
  /// it makes the internal force of the closed chain that two servoed legs form in double support determinate
  /// (with DART's default 1e-9 the solver picked 80-105 N of opposite fore-aft forces on the feet). DART's setting
  /// is process-wide; every step() sets it to its simulator's value. It also softens the joint-limit rows.
  double servo_constraint_mixing = 1e-2;
  /// m: "contact_chains", a chain's joints become constraint servos when its foot comes down (moving downwards)
  /// within this height of the ground, so that the touchdown is taken by force-bounded servos (0: at the first
  /// contact; a velocity-driven leg then takes the impact step rigidly); in [0, 0.1].
  double servo_engage_height = 0.002;
  double servo_full_effort_error = 0.01;   ///< rad: implicit PD servos, the P term reaches the effort limit here
  double servo_time_constant = 0.005;      ///< s: implicit PD servos, kd = kp * this
  bool servo_saturation = true;            ///< bound the servo torque by the effort limit (false: unbounded)
  double joint_damping = 0.0;              ///< N m s/rad added to every joint (the URDF's own damping is kept)
  std::vector<SceneBox> objects;           ///< boxes in the world (a box to pick up, its stand)
  /// Robot links (URDF names) whose collision shapes collide with the objects (e.g. the hands; the other links pass
  /// through them). With "contact_chains", the joints of the chain from the floating base to a grasp link that touches
  /// an object are constraint servos (force-bounded, like a stance leg), so a squeeze is bounded by the effort limits.
  std::vector<std::string> grasp_links;
  /// Spheres that collide with the objects (the link of each is a grasp link: its contact forces are reported and its
  /// chain is servoed like one); a grasp link with spheres collides with the objects by its spheres alone.
  std::vector<ContactSphere> contact_spheres;
  /// The constraint servos of a chain closed only by a grasp link's contact are bounded by this fraction of their
  /// effort limits (the torque a squeeze may take, as a real arm's grip is bounded; the arm's own weight needs a
  /// few N m), in (0, 1].
  double grasp_effort_scale = 1.0;
  /// Coulomb coefficient of the grasp links' shapes (DART takes the smaller of two touching shapes' coefficients);
  /// 0: the robot's `friction`.
  double grasp_friction = 0.0;
  /// With two grasp links or more: while the first two both touch the same free object, the object is welded to the
  /// first one (a rigid attachment, DART's weld constraint); it is released once the second one has been off it for
  /// 0.1 s. (The friction of two iCub palms pressing the sides of a box held it only for a second or two: the palms
  /// sit at the arms' full reach, where the controller cannot keep squeezing as the operator lifts.)
  bool grasp_weld = false;
  ModelMismatch mismatch;  ///< none by default
  /// N m: Coulomb friction of every joint (DART's joint friction constraint; it acts on the joints DART integrates,
  /// implicit PD and constraint servos; a velocity-driven joint's motion is prescribed). 0: none.
  double joint_friction = 0.0;
  std::vector<Push> pushes;  ///< pushes on the base (none by default)
  void validate() const;  ///< throws std::invalid_argument naming the bad field
};

/// \brief The contact state after a physics step, from the contact forces of the constraint solver.
struct ContactState {
  bool foot_contact[2] = {false, false};  ///< left, right: normal force above the threshold
  double foot_force[2] = {0.0, 0.0};      ///< N, normal force on each foot
  Eigen::Vector2d foot_cop[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};  ///< m, world
  /// The ground's wrench on each foot, world frame: [force (N); moment about the world origin (N m)].
  Eigen::Matrix<double, 6, 1> foot_wrench[2] = {Eigen::Matrix<double, 6, 1>::Zero(),
                                                Eigen::Matrix<double, 6, 1>::Zero()};
  double total_force = 0.0;               ///< N, over both feet
  Eigen::Vector2d zmp = Eigen::Vector2d::Zero();  ///< m, world: centre of pressure of the feet's ground contacts
  int num_contacts = 0;                   ///< the feet's contact points with the ground
  /// Per grasp link (SimulatorSettings::grasp_links order): the total normal force (N) the objects exert on it, and
  /// whether it touches one.
  std::vector<double> grasp_force;
  std::vector<bool> grasp_contact;
  int welded_object = -1;  ///< the object welded to the first grasp link (-1: none)
  int welds = 0;           ///< welds made so far
  bool other_contact = false;             ///< a link other than the feet touches the ground (from its shapes)
  std::string other_link;                 ///< its name (setup-reserved; the first one found)
};

/// \brief How a joint is driven in a physics step (see the file comment).
enum class JointDrive {
  kImplicitPd,        ///< DART's implicit spring-damper towards the reference, force-bounded by saturation
  kConstraintServo,   ///< a velocity servo row of DART's constraint solver, force-bounded by the effort limit
  kVelocity,          ///< DART's kinematic VELOCITY actuator (no contact in the joint's subtree)
};

class Simulator {
 public:
  Simulator(const model::RobotModel& model, const SimulatorSettings& settings);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// \brief Sets the robot's state (q: nq, v: nv) and zeroes the commands.
  void reset(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v);
  /// \brief Joint velocity commands (rad/s, nj, configuration order), held until changed; clamped to the limits.
  void setJointVelocityCommand(const Eigen::Ref<const Eigen::VectorXd>& qdot) noexcept;
  /// \brief Position references (rad) and feed-forward velocities (rad/s) for the servos, held until changed;
  /// the references then move on with the velocities.
  void setJointReference(const Eigen::Ref<const Eigen::VectorXd>& q_ref,
                         const Eigen::Ref<const Eigen::VectorXd>& qdot) noexcept;
  /// \brief One physics step; updates contacts().
  void step() noexcept;
  /// \brief The current state in locoman's conventions.
  void state(Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> v) const noexcept;
  [[nodiscard]] const ContactState& contacts() const noexcept;
  [[nodiscard]] double time() const noexcept;
  /// \brief Joint efforts (N m) of the last step: constraint servos, the impulse the constraint solver applied
  /// (exact, joint-limit impulses included); velocity-driven joints, the inverse dynamics of the step's motion;
  /// implicit PD servos, kp (q_ref - q) + kd (v_ff - qdot) at the start of the step (not exactly what DART applied,
  /// see the file comment).
  [[nodiscard]] const Eigen::VectorXd& jointEfforts() const noexcept;
  [[nodiscard]] const Eigen::VectorXd& effortLimit() const noexcept;
  [[nodiscard]] const Eigen::VectorXd& velocityLimit() const noexcept;
  /// \brief Per joint (configuration order): how it was driven in the last step (after reset(): as the settings
  /// start, the contact chains' joints constraint servos).
  [[nodiscard]] const std::vector<JointDrive>& jointDrives() const noexcept;
  /// \brief The pushes begun so far and their delivered impulse.
  [[nodiscard]] const Disturbances& disturbances() const noexcept;
  /// \brief Bodies of the merged skeleton (for tests): total mass (kg) and CoM (world) at the current state.
  [[nodiscard]] int numBodies() const noexcept;
  [[nodiscard]] double totalMass() const noexcept;
  [[nodiscard]] Eigen::Vector3d com() const noexcept;
  [[nodiscard]] double kineticEnergy() const noexcept;  ///< J, of the merged skeleton
  /// \brief World pose of a URDF link or frame of the model, from the simulated skeleton.
  [[nodiscard]] Eigen::Isometry3d framePose(const std::string& name) const;
  /// \brief The objects (SimulatorSettings::objects order): world pose of the centre, linear velocity (m/s).
  [[nodiscard]] int numObjects() const noexcept;
  [[nodiscard]] Eigen::Isometry3d objectPose(int index) const noexcept;
  [[nodiscard]] Eigen::Vector3d objectVelocity(int index) const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace locoman::sim
