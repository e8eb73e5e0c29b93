#include <cstdio>

#include "locoman/io/robot_config.hpp"

int main() {
  const auto robot = locoman::io::loadRobot(std::string(LOCOMAN_DATA_DIR) + "/problems/icub/robot.yaml");
  auto data = robot.model->createData();
  data.update(*robot.model, robot.model->zeroConfiguration(), Eigen::VectorXd::Zero(robot.model->nv()));
  std::printf("consumer: %s, %d joints, %.4f kg, CoM z %.4f m\n", robot.description.name.c_str(), robot.model->nj(),
              robot.model->totalMass(), data.com().z());
  return robot.model->nj() == 32 ? 0 : 1;
}
