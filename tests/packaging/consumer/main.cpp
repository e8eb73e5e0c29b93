#include <cmath>
#include <cstdio>

#include "locoman/io/robot_config.hpp"
#include "locoman/qp/solver.hpp"

int main() {
  const auto robot = locoman::io::loadRobot(std::string(LOCOMAN_DATA_DIR) + "/problems/icub/robot.yaml");
  auto data = robot.model->createData();
  data.update(*robot.model, robot.model->zeroConfiguration(), Eigen::VectorXd::Zero(robot.model->nv()));
  std::printf("consumer: %s, %d joints, %.4f kg, CoM z %.4f m\n", robot.description.name.c_str(), robot.model->nj(),
              robot.model->totalMass(), data.com().z());
  // A two-variable QP through the installed solver registry: min 1/2 |x|^2 - x0 s.t. x0 + x1 = 1 -> x = (1, 0).
  locoman::qp::Problem p;
  p.n = 2;
  p.m = 1;
  p.P = Eigen::MatrixXd(Eigen::Matrix2d::Identity()).sparseView();
  p.q = Eigen::Vector2d(-1.0, 0.0);
  p.A = Eigen::MatrixXd(Eigen::RowVector2d(1.0, 1.0)).sparseView();
  p.l = p.u = Eigen::VectorXd::Ones(1);
  p.P.makeCompressed();
  p.A.makeCompressed();
  auto solver = locoman::qp::makeSolver("ipm");
  (void)solver->setup(p, locoman::qp::Settings{});
  const auto status = solver->solve(p);
  std::printf("consumer: qp %s x = (%.6f, %.6f)\n", locoman::qp::toString(status), solver->x()[0], solver->x()[1]);
  const bool qp_ok = status == locoman::qp::Status::kSolved && std::abs(solver->x()[0] - 1.0) < 1e-6;
  return robot.model->nj() == 32 && qp_ok ? 0 : 1;
}
