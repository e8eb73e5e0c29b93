// `locoman model ...`: inspect a robot specification and compute its home posture.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <sstream>

#include "apps/commands.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/model/home_posture.hpp"
#include "locoman/model/robot_model.hpp"

namespace locoman::apps {

namespace {

struct ModelOptions {
  std::string robot = "problems/icub/robot.yaml";
  std::string out;
};

std::string fmtLimit(double v) {
  if (!std::isfinite(v)) return "none";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// Soles' mean height and the CoM above it for one configuration.
void printPosture(const model::RobotModel& m, const model::RobotDescription& d, const Eigen::VectorXd& q,
                  const char* label) {
  auto data = m.createData();
  data.update(m, q, Eigen::VectorXd::Zero(m.nv()));
  const Eigen::Vector3d l = data.framePose(m, m.frameId(d.frames.left_sole)).translation();
  const Eigen::Vector3d r = data.framePose(m, m.frameId(d.frames.right_sole)).translation();
  const double sole_z = 0.5 * (l.z() + r.z());
  std::printf("%s\n", label);
  std::printf("  CoM height above the soles   %.4f m (world CoM %.4f %.4f %.4f m)\n", data.com().z() - sole_z,
              data.com().x(), data.com().y(), data.com().z());
  std::printf("  base height above the soles  %.4f m\n", q[2] - sole_z);
  std::printf("  sole distance                %.4f m\n", (l - r).norm());
  std::printf("  %-12s %-10s position %.4f %.4f %.4f m\n", "left sole", d.frames.left_sole.c_str(), l.x(), l.y(), l.z());
  std::printf("  %-12s %-10s position %.4f %.4f %.4f m\n", "right sole", d.frames.right_sole.c_str(), r.x(), r.y(),
              r.z());
}

int runInfo(const ModelOptions& opt) {
  const io::Robot robot = io::loadRobot(opt.robot);
  const auto& m = *robot.model;
  const auto& d = robot.description;
  std::printf("robot            %s (%s)\n", d.name.c_str(), opt.robot.c_str());
  std::printf("urdf             %s\n", m.urdfPath().c_str());
  std::printf("joints           %d actuated (nq = %d, nv = %d with the floating base '%s')\n", m.nj(), m.nq(), m.nv(),
              m.baseLink().c_str());
  std::printf("frames           %d links; kinematic segments %zu\n", m.numFrames(), m.tree().parent.size());
  std::printf("mass             %.4f kg\n", m.totalMass());
  std::printf("feet             left %s, right %s; sole %.3f x %.3f m, centre (%.4f, %.4f) m in the left sole frame, "
              "face %.4f m below it\n",
              d.frames.left_sole.c_str(), d.frames.right_sole.c_str(), d.sole.length, d.sole.width, d.sole.centre.x(),
              d.sole.centre.y(), d.sole.face_below_frame);
  std::printf("hands, head      %s, %s; %s; waist %s, torso %s\n", d.frames.left_hand.c_str(), d.frames.right_hand.c_str(),
              d.frames.head.c_str(), d.frames.waist.c_str(), d.frames.torso.c_str());
  printPosture(m, d, m.zeroConfiguration(), "posture q = 0 (URDF zero)");
  if (d.home) {
    printPosture(m, d, d.home->q, "home posture (stored)");
    auto it = d.home->provenance.find("command");
    if (it != d.home->provenance.end()) std::printf("  made by: %s\n", it->second.c_str());
  } else {
    std::printf("home posture     not computed yet (run `locoman model home --robot %s`)\n", opt.robot.c_str());
  }
  std::printf("limits (rad, rad/s, N m; 'none' = not given by the URDF)\n");
  std::printf("  %-18s %9s %9s %9s %9s\n", "joint", "lower", "upper", "velocity", "effort");
  const auto& lim = m.limits();
  for (int j = 0; j < m.nj(); ++j) {
    std::printf("  %-18s %9.4f %9.4f %9s %9s\n", m.jointNames()[j].c_str(), lim.lower[j], lim.upper[j],
                fmtLimit(lim.velocity[j]).c_str(), fmtLimit(lim.effort[j]).c_str());
  }
  return kExitOk;
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string utcNow() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

int runHome(const ModelOptions& opt) {
  const io::Robot robot = io::loadRobot(opt.robot);
  const auto& m = *robot.model;
  const auto& d = robot.description;
  const auto t0 = std::chrono::steady_clock::now();
  const model::HomePostureResult res = model::solveHomePosture(m, d.home_problem);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("home posture: %s, status %s, %d evaluations, objective %.6g, max constraint violation %.3g, %.1f ms\n",
              res.success ? "solved" : "FAILED", res.status.c_str(), res.evaluations, res.objective,
              res.max_constraint_violation, ms);
  if (!res.success) return kExitFailed;
  model::HomePosture hp;
  hp.q = res.q;
  std::ostringstream problem;
  const auto& p = d.home_problem;
  problem << "com_height=" << p.com_height << " com_forward_offset=" << p.com_forward_offset
          << " sole_distance=" << p.sole_distance << " base_yaw=" << p.base_yaw << " joint_weight=" << p.joint_weight
          << " base_orientation_weight=" << p.base_orientation_weight << " limit_margin=" << p.limit_margin
          << " reference_joints=" << p.reference.size();
  hp.provenance = {{"command", "locoman model home --robot " + opt.robot},
                   {"solver", res.solver},
                   {"status", res.status},
                   {"evaluations", std::to_string(res.evaluations)},
                   {"objective", sci(res.objective)},
                   {"max_constraint_violation", sci(res.max_constraint_violation)},
                   {"problem", problem.str()},
                   {"robot_spec", opt.robot},
                   {"generated_utc", utcNow()}};
  const std::string out = opt.out.empty() ? d.home_posture_file : opt.out;
  io::writeHomePosture(out, m, hp);
  std::printf("wrote %s\n", out.c_str());
  printPosture(m, d, hp.q, "home posture");
  return kExitOk;
}

}  // namespace

void addModelCommands(CLI::App& app, Job& job) {
  auto opt = std::make_shared<ModelOptions>();
  CLI::App* model = app.add_subcommand("model", "Inspect a robot specification and compute its home posture");
  model->require_subcommand(1);

  CLI::App* info = model->add_subcommand("info", "Print joint count, mass, CoM height, foot frames and limits");
  info->add_option("--robot", opt->robot, "Robot specification (YAML)")->capture_default_str()->check(CLI::ExistingFile);
  info->callback([&job, opt] { job = [opt] { return runInfo(*opt); }; });

  CLI::App* home = model->add_subcommand(
      "home", "Solve the walking home posture (NLopt SLSQP) and store it in the robot's home posture file");
  home->add_option("--robot", opt->robot, "Robot specification (YAML)")->capture_default_str()->check(CLI::ExistingFile);
  home->add_option("--out", opt->out, "Write here instead of the file named in the specification");
  home->callback([&job, opt] { job = [opt] { return runHome(*opt); }; });
}

}  // namespace locoman::apps
