#include "locoman/console/console.hpp"

namespace locoman::console {

Console::Console(const model::RobotModel& model, const SceneOptions& scene, const ServerSettings& server)
    : scene_(buildScene(model, scene)), slot_(std::make_unique<SnapshotSlot>()) {
  publisher_ = std::make_unique<Publisher>(model, scene_, *slot_);
  server_ = std::make_unique<Server>(server, scene_, *slot_, inbox_);
}

Console::~Console() { server_.reset(); }

}  // namespace locoman::console
