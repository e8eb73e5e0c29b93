// Fuzz target: URDF robot descriptions (model::RobotModel: the project's structural check, then DART's loader).
// The one file-based target: both read the file themselves (DART's parseSkeleton takes a URI), and an in-memory
// entry point would change include/locoman/model/robot_model.hpp, which most of the project includes. Its cost per
// input is DART's skeleton build, not the scratch file (docs/fuzzing.md).
#include "fuzz_support.hpp"
#include "locoman/model/robot_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = locoman::fuzz::inputFile("robot.urdf", data, size);
  locoman::fuzz::expectCleanError([&] {
    locoman::model::RobotModelSettings settings;
    settings.urdf_path = path.string();
    const locoman::model::RobotModel model(settings);
  });
  return 0;
}
