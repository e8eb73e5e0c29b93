#pragma once
/// \file
/// \brief The offline pipeline: specification -> plan and keyframes -> initial guess (the whole-body controller
/// run kinematically) -> collocation NLP -> Ipopt -> trajectory (knots with velocities, CoM, ZMP, soles, forces)
/// and its provenance (meta.yaml).

#include <Eigen/Core>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/offline/collocation.hpp"
#include "locoman/offline/motion.hpp"
#include "locoman/qp/nlp.hpp"
#include "locoman/trajectory/trajectory.hpp"

namespace locoman::offline {

/// \brief Files the result depends on, hashed (SHA-256 of their bytes, lower-case hex).
struct Provenance {
  std::string spec_file, spec_sha256;
  std::string robot_file, robot_sha256;
  std::string urdf_file, urdf_sha256;
  std::string home_file, home_sha256;
  std::string commit = "unknown";  ///< producer commit (git rev-parse HEAD, "+dirty" with local changes)
  std::string command;             ///< the command line that produced it
};

struct OptimisationResult {
  MotionPlan plan;
  qp::NlpResult solve;
  trajectory::Trajectory trajectory;
  Eigen::MatrixXd guess_q;          ///< the initial guess (nq x knots)
  double guess_max_violation = 0.0; ///< of the NLP at the initial guess
  std::string guess_worst_row;
  double plan_time = 0.0, guess_time = 0.0, build_time = 0.0;  ///< s
  int variables = 0, constraints = 0, jacobian_nonzeros = 0, hessian_nonzeros = 0;
  std::vector<std::pair<std::string, double>> cost_breakdown;
  std::vector<std::pair<std::string, std::string>> solver_options;
};

/// \brief Runs the pipeline. `progress` is called after every Ipopt iteration (return false to stop: the last
/// iterate is kept and reported as interrupted). Throws locoman::Error for an unreachable keyframe.
[[nodiscard]] OptimisationResult optimise(const MotionSpec& spec, const model::RobotModel& model,
                                          const model::RobotDescription& description, const Provenance& provenance,
                                          const qp::NlpProgressCallback& progress = {},
                                          const CollocationOptions& options = {});

/// \brief The trajectory of knot configurations and forces: velocities from the clamped splines, CoM, ZMP (the
/// centre of pressure of the foot forces), soles from the model.
[[nodiscard]] trajectory::Trajectory makeTrajectory(const MotionSpec& spec, const MotionPlan& plan,
                                                    const std::vector<PointDefinition>& points,
                                                    const Eigen::MatrixXd& q, const Eigen::MatrixXd& forces,
                                                    const model::RobotModel& model,
                                                    const model::RobotDescription& description,
                                                    const Provenance& provenance);

/// \brief meta.yaml: provenance, the solver and its options, status, iterations, objective, largest violation,
/// wall time, problem size, cost terms, library versions, the seat box.
[[nodiscard]] std::string metaYaml(const MotionSpec& spec, const OptimisationResult& result,
                                   const Provenance& provenance);

/// \brief SHA-256 of a file's bytes (lower-case hex). Throws locoman::Error when it cannot be read.
[[nodiscard]] std::string sha256File(const std::string& path);

/// \brief "dart 6.12.1" style versions of the libraries the result depends on.
[[nodiscard]] std::map<std::string, std::string> libraryVersions();

}  // namespace locoman::offline
