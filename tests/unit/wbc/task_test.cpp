// The controller's tasks as objects (wbc/task.hpp, wbc/task_registry.hpp): every registered type against central
// finite differences of its own error, its declared Jacobian pattern, its targets; the registry's checks; a type
// added from outside the library; the allocation-free step with every type enabled; the two newer types
// (relative_position, joint) in closed kinematic loops.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <random>

#include "locoman/io/robot_config.hpp"
#include "locoman/wbc/task_registry.hpp"
#include "locoman/wbc/whole_body_controller.hpp"
#include "../../support/alloc_counter.hpp"
#include "../../support/test_paths.hpp"

namespace locoman::wbc {
namespace {

class TaskTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { robot_ = new io::Robot(io::loadRobot(locoman::testing::icubRobotYaml())); }
  static void TearDownTestSuite() {
    delete robot_;
    robot_ = nullptr;
  }
  const model::RobotModel& model() const { return *robot_->model; }
  Eigen::VectorXd home() const { return robot_->description.home->q; }
  static io::Robot* robot_;
};
io::Robot* TaskTest::robot_ = nullptr;

// Settings for a type, filled from its declared keys alone (so a new type is covered without editing this test):
// the right hand as the frame, the left hand for a frame key, four joints from four chains for a joint list, and
// one variant per choice of a choice key.
std::vector<TaskSettings> samplesOf(const TaskTypeInfo& type) {
  TaskSettings s;
  s.name = type.name;
  s.type = type.name;
  s.gain = 5.0;
  s.weight = 1.0;
  if (type.needs_frame) s.frame = "r_hand_dh_frame";
  std::vector<TaskSettings> out = {s};
  for (const ParameterSpec& p : type.parameters) {
    std::vector<TaskSettings> next;
    for (TaskSettings base : out) {
      switch (p.kind) {
        case ParameterKind::kFrame:
          base.parameters.setString(p.key, "l_hand_dh_frame");
          next.push_back(base);
          break;
        case ParameterKind::kJointList:
          base.parameters.setStrings(p.key, {"neck_yaw", "r_elbow", "torso_pitch", "l_knee"});
          next.push_back(base);
          break;
        case ParameterKind::kNumber:
          base.parameters.setNumber(p.key, 0.1);
          next.push_back(base);
          break;
        case ParameterKind::kChoice:
          for (const std::string& c : p.choices) {
            TaskSettings v = base;
            v.parameters.setString(p.key, c);
            v.name += "_" + c;
            next.push_back(v);
          }
          if (!p.required) next.push_back(base);
          break;
      }
    }
    out = next;
  }
  return out;
}

Eigen::VectorXd randomConfiguration(const model::RobotModel& m, const Eigen::VectorXd& home, std::mt19937& rng) {
  std::normal_distribution<double> n01;
  Eigen::VectorXd q = home;
  q.head<3>() += Eigen::Vector3d(n01(rng), n01(rng), n01(rng)) * 0.1;
  Eigen::Quaterniond Q(Eigen::AngleAxisd(0.3, Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized()));
  Q = Q * Eigen::Quaterniond(q[6], q[3], q[4], q[5]);
  q.segment<4>(3) << Q.x(), Q.y(), Q.z(), Q.w();
  for (int j = 0; j < m.nj(); ++j) q[7 + j] += 0.2 * n01(rng);
  return q;
}

// J v against the central difference of the error along v: d e / dt = -J v (the target fixed). Orientation errors
// are log(R_target R'), whose derivative is -omega at zero error only, so every task is checked with its target at
// the current value (holdCurrent); tasks with a vector target (error = target - value) also with the target at
// another configuration's value. Entries outside the declared pattern are exactly zero; a selection pattern's J is
// its unit rows; the reference is the feed-forward plus gain times the error.
TEST_F(TaskTest, EveryRegisteredTypeMatchesFiniteDifferencesOfItsError) {
  const auto& m = model();
  const TaskRegistry& registry = defaultTaskRegistry();
  ASSERT_GE(registry.types().size(), 8u);
  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  auto kin = m.createData();
  const Eigen::VectorXd zero_v = Eigen::VectorXd::Zero(m.nv());
  int checked = 0, vector_tasks = 0;
  for (const TaskTypeInfo& type : registry.types()) {
    for (const TaskSettings& settings : samplesOf(type)) {
      SCOPED_TRACE(settings.name);
      const std::unique_ptr<Task> task = registry.create(settings, m);
      const int rows = task->rows();
      ASSERT_GT(rows, 0);
      const Eigen::VectorXd zeros = Eigen::VectorXd::Zero(rows);
      const bool vector_target = task->setTarget(zeros, zeros);
      vector_tasks += vector_target ? 1 : 0;
      auto errorAt = [&](const Eigen::VectorXd& qq) -> Eigen::VectorXd {
        kin.update(m, qq, zero_v);
        task->update(m, kin, qq);
        return task->error();
      };
      auto holdAt = [&](const Eigen::VectorXd& qq) {
        kin.update(m, qq, zero_v);
        task->holdCurrent(m, kin, qq);
      };
      auto checkJacobian = [&](const Eigen::VectorXd& q, const char* where) {
        const Eigen::VectorXd e = errorAt(q);
        ASSERT_EQ(e.size(), rows);
        const Eigen::MatrixXd J = task->jacobian();
        ASSERT_EQ(J.rows(), rows);
        ASSERT_EQ(J.cols(), m.nv());
        const JacobianPattern& pattern = task->pattern();
        for (int c = 0; c < m.nv(); ++c) {
          const bool listed = std::find(pattern.columns.begin(), pattern.columns.end(), c) != pattern.columns.end();
          if (!listed) {
            EXPECT_EQ(J.col(c).norm(), 0.0) << "column " << c << " outside the pattern";
          }
        }
        if (pattern.kind == JacobianPattern::Kind::kSelection) {
          for (int r = 0; r < rows; ++r) {
            Eigen::RowVectorXd unit = Eigen::RowVectorXd::Zero(m.nv());
            unit[pattern.columns[r]] = 1.0;
            EXPECT_EQ((J.row(r) - unit).norm(), 0.0);
          }
        }
        const double h = 1e-6;
        for (int k = 0; k < 3; ++k) {
          Eigen::VectorXd dv(m.nv());
          for (int i = 0; i < m.nv(); ++i) dv[i] = n01(rng);
          Eigen::VectorXd qp(m.nq()), qm(m.nq());
          m.integrate(q, dv, h, qp);
          m.integrate(q, dv, -h, qm);
          const Eigen::VectorXd fd = (errorAt(qp) - errorAt(qm)) / (2.0 * h);
          EXPECT_LT((-J * dv - fd).norm(), 1e-6 * std::max(1.0, fd.norm())) << where;
          ++checked;
        }
      };
      for (int trial = 0; trial < 3; ++trial) {
        const Eigen::VectorXd q = randomConfiguration(m, home(), rng);
        holdAt(q);
        EXPECT_LT(errorAt(q).norm(), 1e-12) << "holdCurrent leaves an error";
        checkJacobian(q, "at the target");
        if (!vector_target) continue;
        const Eigen::VectorXd q_other = randomConfiguration(m, home(), rng);
        holdAt(q_other);
        EXPECT_GT(errorAt(q).norm(), 1e-3);
        checkJacobian(q, "target at another configuration's value");
        // error = target - value: moving the target moves the error by as much; r = ff + gain * e.
        const Eigen::VectorXd ff = Eigen::VectorXd::LinSpaced(rows, -0.3, 0.4);
        ASSERT_TRUE(task->setTarget(zeros, ff));
        const Eigen::VectorXd minus_value = errorAt(q);
        EXPECT_LT((task->reference() - (ff + settings.gain * minus_value)).norm(), 1e-12);
        const Eigen::VectorXd shift = Eigen::VectorXd::LinSpaced(rows, 0.01, 0.02);
        ASSERT_TRUE(task->setTarget(shift, ff));
        EXPECT_LT((errorAt(q) - (minus_value + shift)).norm(), 1e-12);
        EXPECT_FALSE(task->setTarget(Eigen::VectorXd::Zero(rows + 1), Eigen::VectorXd::Zero(rows + 1)));
      }
    }
  }
  EXPECT_GE(checked, 10 * 3 * 3);
  EXPECT_GE(vector_tasks, 8);  // com, position, height, posture, relative_position (3), joint
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

#define EXPECT_ERROR_HAS(statement, fragment)                          \
  do {                                                                 \
    const std::string message_ = errorOf([&] { statement; });          \
    EXPECT_NE(message_.find(fragment), std::string::npos) << message_; \
  } while (false)

TaskSettings relative(const std::string& name = "box") {
  TaskSettings t;
  t.name = name;
  t.type = "relative_position";
  t.frame = "r_hand_dh_frame";
  t.parameters.setString("relative_to", "l_hand_dh_frame");
  return t;
}

TEST_F(TaskTest, RegistryNamesTheKnownTypesAndChecksEachTypesKeys) {
  const auto& m = model();
  const TaskRegistry& r = defaultTaskRegistry();
  EXPECT_EQ(r.names(), (std::vector<std::string>{"com", "pose", "position", "orientation", "height", "posture",
                                                  "relative_position", "joint"}));
  EXPECT_ERROR_HAS((void)r.get("comm"), "unknown task type 'comm' (known types: com, pose, position, orientation, "
                                        "height, posture, relative_position, joint)");
  TaskSettings t = relative();
  EXPECT_NO_THROW(r.check(t));
  t.type = "joints";
  EXPECT_ERROR_HAS(r.check(t), "task 'box': unknown task type 'joints' (known types: com, pose");
  t = relative();
  t.parameters.erase("relative_to");
  EXPECT_ERROR_HAS(r.check(t), "task 'box' (relative_position): missing key 'relative_to' (the reference frame)");
  t = relative();
  t.parameters.setStrings("relative_to", {"l_hand_dh_frame"});
  EXPECT_ERROR_HAS(r.check(t), "'relative_to' must be a frame name");
  t = relative();
  t.parameters.setString("expressed_in", "base");
  EXPECT_ERROR_HAS(r.check(t), "'expressed_in' must be one of relative_to, world, got 'base'");
  t = relative();
  t.parameters.setString("joints", "neck_yaw");
  EXPECT_ERROR_HAS(r.check(t), "unknown key 'joints' (keys of a relative_position task: type, frame, gain, weight, "
                               "priority, enabled, relative_to, expressed_in)");
  t = relative();
  t.frame.clear();
  EXPECT_ERROR_HAS(r.check(t), "needs a frame");
  t.type = "com";
  t.frame = "root_link";
  t.parameters = {};
  EXPECT_ERROR_HAS(r.check(t), "a com task takes no frame (got 'root_link')");
  // Against the model: names with their closest match, and what only the type can tell.
  t = relative();
  t.parameters.setString("relative_to", "l_hand_dh_fram");
  EXPECT_ERROR_HAS((void)r.create(t, m),
                   "relative_to: unknown frame 'l_hand_dh_fram' (did you mean 'l_hand_dh_frame'?)");
  t = relative();
  t.parameters.setString("relative_to", "r_hand_dh_frame");
  EXPECT_ERROR_HAS((void)r.create(t, m), "relative_to must differ from frame");
  t = relative();
  t.parameters.setString("relative_to", "r_hand");  // the same rigid body as r_hand_dh_frame
  EXPECT_ERROR_HAS((void)r.create(t, m), "rigidly attached");
  TaskSettings j;
  j.name = "neck";
  j.type = "joint";
  j.parameters.setStrings("joints", {"neck_yaw", "neck_yaw"});
  EXPECT_ERROR_HAS(r.check(j), "'joints' names joint 'neck_yaw' twice");
  j.parameters.setStrings("joints", {"neck_yw"});
  EXPECT_ERROR_HAS((void)r.create(j, m), "joints: unknown joint 'neck_yw' (did you mean 'neck_yaw'?)");
  j.parameters.setStrings("joints", {});
  EXPECT_ERROR_HAS(r.check(j), "must list at least one joint");
  // Registration itself.
  TaskRegistry mine = r;
  EXPECT_ERROR_HAS(mine.add(r.get("com")), "'com' is registered twice");
  TaskTypeInfo clash = r.get("com");
  clash.name = "com2";
  clash.parameters = {{"gain", ParameterKind::kNumber, true, {}, ""}};
  EXPECT_ERROR_HAS(mine.add(clash), "parameter key 'gain' is empty, common to every task, or declared twice");
  // The controller's own check of the settings goes through the same registry.
  ControllerSettings cs;
  TaskSettings c;
  c.name = "c";
  c.type = "centroid";
  cs.tasks = {c};
  EXPECT_ERROR_HAS(cs.validate(), "unknown task type 'centroid' (known types: com, pose");
  EXPECT_ERROR_HAS((void)WholeBodyController(m, cs), "unknown task type 'centroid'");
}

// A type defined outside the library (here: the CoM's horizontal position, 2 rows) is registered in a copy of the
// default registry and driven by the controller like a built-in one.
class ComXyTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    kin.comJacobian(model, J3_);
    J_ = J3_.topRows<2>();
    e_ = target_ - kin.com().head<2>();
    r_ = gain() * e_;
  }
  bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                 const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept override {
    if (value.size() != 2 || velocity.size() != 2) return false;
    target_ = value;
    return true;
  }
  void holdCurrent(const model::RobotModel& /*model*/, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    target_ = kin.com().head<2>();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& /*settings*/,
                  JacobianPattern& pattern) override {
    for (int c = 0; c < model.nv(); ++c) pattern.columns.push_back(c);
    J3_ = Eigen::MatrixXd::Zero(3, model.nv());
    return 2;
  }
  Eigen::MatrixXd J3_;
  Eigen::Vector2d target_ = Eigen::Vector2d::Zero();
};

TEST_F(TaskTest, ATypeRegisteredFromOutsideTheLibraryRunsInTheController) {
  const auto& m = model();
  TaskRegistry registry = defaultTaskRegistry();
  TaskTypeInfo type;
  type.name = "com_xy";
  type.summary = "the CoM's horizontal position, 2 rows";
  type.create = [] { return std::make_unique<ComXyTask>(); };
  registry.add(type);
  ControllerSettings s;
  TaskSettings t;
  t.name = "balance";
  t.type = "com_xy";
  t.gain = 10.0;
  t.weight = 10.0;
  TaskSettings p;
  p.name = "posture";
  p.type = "posture";
  p.gain = 5.0;
  p.weight = 0.01;
  s.tasks = {t, p};
  EXPECT_ERROR_HAS((void)WholeBodyController(m, s), "unknown task type 'com_xy'");  // not in the default registry
  WholeBodyController c(m, s, registry);
  auto kin = m.createData();
  Eigen::VectorXd q = home();
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
  kin.update(m, q, v);
  const Eigen::Isometry3d L = kin.framePose(m, m.frameId("l_sole")), R = kin.framePose(m, m.frameId("r_sole"));
  c.setContacts(true, L, true, R);
  const Eigen::Vector2d target = kin.com().head<2>() + Eigen::Vector2d(0.0, 0.03);
  ASSERT_TRUE(c.setTarget(c.taskIndex("balance"), target, Eigen::Vector2d::Zero()));
  EXPECT_FALSE(c.setComTarget(c.taskIndex("balance"), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  c.setPostureTarget(c.taskIndex("posture"), q.tail(m.nj()));
  for (int k = 0; k < 200; ++k) {
    const Command& cmd = c.step(q, v);
    ASSERT_FALSE(cmd.held);
    q = cmd.q_next;
  }
  kin.update(m, q, v);
  EXPECT_LT((kin.com().head<2>() - target).norm(), 2e-3);
  EXPECT_LT((kin.framePose(m, m.frameId("l_sole")).translation() - L.translation()).norm(), 1e-4);
}

// Every built-in type at once (two relative_position variants), weighted and as a strict cascade.
ControllerSettings everyType(bool strict) {
  ControllerSettings s;
  for (const TaskTypeInfo& type : defaultTaskRegistry().types()) {
    for (TaskSettings t : samplesOf(type)) {
      t.weight = 0.1;
      t.priority = strict ? (t.type == "com" ? 0 : 1) : 0;
      if (type.lowest_priority_only) t.priority = strict ? 2 : 0;
      if (t.type == "pose") t.frame = "r_sole";
      if (t.type == "orientation") t.frame = "root_link";
      if (t.type == "height") t.frame = "chest";
      if (t.type == "position") t.frame = "head";
      s.tasks.push_back(t);
    }
  }
  return s;
}

// Targets set and steps taken with every type enabled, without a single heap allocation.
TEST_F(TaskTest, StepWithEveryTypeEnabledIsAllocationFree) {
  const auto& m = model();
  for (bool strict : {false, true}) {
    SCOPED_TRACE(strict ? "strict" : "weighted");
    WholeBodyController c(m, everyType(strict));
    EXPECT_EQ(c.numTasks(), 10);  // relative_position three times: each expressed_in, and its default
    EXPECT_EQ(c.numLevels(), strict ? 3 : 1);
    auto kin = m.createData();
    Eigen::VectorXd q = home();
    const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
    kin.update(m, q, v);
    const Eigen::Isometry3d L = kin.framePose(m, m.frameId("l_sole"));
    const Eigen::Isometry3d waist = kin.framePose(m, m.frameId("root_link"));
    Eigen::Isometry3d R = kin.framePose(m, m.frameId("r_sole"));
    c.setContacts(true, L, false, R);
    std::vector<Eigen::VectorXd> value(c.numTasks());
    for (int i = 0; i < c.numTasks(); ++i) {
      c.setEnabled(i, true);
      value[i] = Eigen::VectorXd::Zero(c.taskObject(i).rows());
    }
    auto setTargets = [&](int k) {
      for (int i = 0; i < c.numTasks(); ++i) {
        const std::string& type = c.task(i).type;
        if (type == "pose") {
          R.translation().z() += 1e-4;
          EXPECT_TRUE(c.setPoseTarget(i, R, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
        } else if (type == "orientation") {
          EXPECT_TRUE(c.setPoseTarget(i, waist, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
        } else {
          value[i].setConstant(0.001 * k);
          EXPECT_TRUE(c.setTarget(i, value[i], value[i]));
        }
      }
    };
    for (int k = 0; k < 5; ++k) {
      setTargets(k);
      q = c.step(q, v).q_next;
    }
    if (locoman::testing::allocationCountingAvailable()) {
      locoman::testing::ScopedAllocationCount count;
      for (int k = 5; k < 25; ++k) {
        setTargets(k);
        const Command& cmd = c.step(q, v);
        q = cmd.q_next;
      }
      EXPECT_EQ(count.count(), 0u);
    }
    EXPECT_EQ(c.failures(), 0);
  }
}

// relative_position in a closed kinematic loop: the right hand moves 5 cm further from the left one (a box grasp
// widening) while the feet and the CoM stay; checked on the frames' poses directly.
TEST_F(TaskTest, RelativePositionTaskMovesOneHandRelativeToTheOther) {
  const auto& m = model();
  for (const std::string axes : {"relative_to", "world"}) {
    SCOPED_TRACE(axes);
    ControllerSettings s;
    TaskSettings com;
    com.name = "com";
    com.type = "com";
    com.weight = 10.0;
    TaskSettings box = relative();
    box.gain = 10.0;
    box.weight = 1.0;
    box.parameters.setString("expressed_in", axes);
    TaskSettings posture;
    posture.name = "posture";
    posture.type = "posture";
    posture.gain = 5.0;
    posture.weight = 0.001;
    s.tasks = {com, box, posture};
    WholeBodyController c(m, s);
    auto kin = m.createData();
    Eigen::VectorXd q = home();
    const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
    kin.update(m, q, v);
    const model::FrameId lh = m.frameId("l_hand_dh_frame"), rh = m.frameId("r_hand_dh_frame");
    auto relativeNow = [&] {
      const Eigen::Isometry3d a = kin.framePose(m, rh), b = kin.framePose(m, lh);
      const Eigen::Vector3d d = a.translation() - b.translation();
      return axes == "world" ? d : Eigen::Vector3d(b.linear().transpose() * d);
    };
    const Eigen::Isometry3d L = kin.framePose(m, m.frameId("l_sole")), R = kin.framePose(m, m.frameId("r_sole"));
    const Eigen::Vector3d com0 = kin.com();
    const Eigen::Vector3d start = relativeNow();
    const Eigen::Vector3d target = start + 0.05 * start.normalized();
    c.setContacts(true, L, true, R);
    c.setComTarget(c.taskIndex("com"), com0, Eigen::Vector3d::Zero());
    c.setPostureTarget(c.taskIndex("posture"), q.tail(m.nj()));
    ASSERT_TRUE(c.setTarget(c.taskIndex("box"), target, Eigen::Vector3d::Zero()));
    for (int k = 0; k < 300; ++k) {
      const Command& cmd = c.step(q, v);
      ASSERT_FALSE(cmd.held);
      q = cmd.q_next;
    }
    kin.update(m, q, v);
    EXPECT_LT((relativeNow() - target).norm(), 2e-3) << "from " << (start - target).norm();
    EXPECT_LT((kin.framePose(m, m.frameId("l_sole")).translation() - L.translation()).norm(), 1e-4);
    EXPECT_LT((kin.com() - com0).norm(), 5e-3);
  }
}

// A joint task above the posture in a strict cascade wins exactly; at the same level it is a weighted compromise.
TEST_F(TaskTest, JointTaskAboveThePostureReachesItsTarget) {
  const auto& m = model();
  auto run = [&](bool strict) -> Eigen::Vector2d {
    ControllerSettings s;
    TaskSettings neck;
    neck.name = "neck";
    neck.type = "joint";
    neck.gain = 10.0;
    neck.weight = 0.01;
    neck.parameters.setStrings("joints", {"neck_yaw", "neck_pitch"});
    TaskSettings posture;
    posture.name = "posture";
    posture.type = "posture";
    posture.gain = 10.0;
    posture.weight = 0.01;
    posture.priority = strict ? 1 : 0;
    s.tasks = {neck, posture};
    WholeBodyController c(m, s);
    auto kin = m.createData();
    Eigen::VectorXd q = home();
    const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
    kin.update(m, q, v);
    c.setContacts(true, kin.framePose(m, m.frameId("l_sole")), true, kin.framePose(m, m.frameId("r_sole")));
    c.setPostureTarget(c.taskIndex("posture"), q.tail(m.nj()));
    const Eigen::Vector2d target(0.3, -0.2);
    EXPECT_TRUE(c.setPostureTarget(c.taskIndex("neck"), target));  // the joint positions, zero feed-forward
    for (int k = 0; k < 300; ++k) q = c.step(q, v).q_next;
    return Eigen::Vector2d(q[7 + m.jointIndex("neck_yaw")], q[7 + m.jointIndex("neck_pitch")]) - target;
  };
  EXPECT_LT(run(true).norm(), 1e-4);
  EXPECT_GT(run(false).norm(), 0.1);  // equal weights: half way
}

// A task never given a target holds the value of the first step's state (here the neck at 0.2 rad of yaw,
// against a posture that wants 0.5): it does not pull towards a default of zero.
TEST_F(TaskTest, ATaskWithoutATargetHoldsWhereItStarted) {
  const auto& m = model();
  ControllerSettings s;
  TaskSettings neck;
  neck.name = "neck";
  neck.type = "joint";
  neck.gain = 10.0;
  neck.weight = 1.0;
  neck.parameters.setStrings("joints", {"neck_yaw"});
  TaskSettings posture;
  posture.name = "posture";
  posture.type = "posture";
  posture.gain = 10.0;
  posture.weight = 0.01;
  s.tasks = {neck, posture};
  WholeBodyController c(m, s);
  auto kin = m.createData();
  Eigen::VectorXd q = home();
  const int yaw = m.jointIndex("neck_yaw");
  q[7 + yaw] = 0.2;
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
  kin.update(m, q, v);
  c.setContacts(true, kin.framePose(m, m.frameId("l_sole")), true, kin.framePose(m, m.frameId("r_sole")));
  Eigen::VectorXd joints = q.tail(m.nj());
  joints[yaw] = 0.5;
  c.setPostureTarget(c.taskIndex("posture"), joints);
  for (int k = 0; k < 300; ++k) q = c.step(q, v).q_next;
  // The weighted optimum of 1 (y - 0.2)^2 + 0.01 (y - 0.5)^2.
  EXPECT_NEAR(q[7 + yaw], (0.2 + 0.01 * 0.5) / 1.01, 1e-4);
}

}  // namespace
}  // namespace locoman::wbc
