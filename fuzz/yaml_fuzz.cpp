// Fuzz target: the YAML configurations that stand alone (no robot model needed to read them), through the io
// module's strict readers (yaml-cpp, then MapReader), each from its in-memory entry point (what the file reader
// runs on the text after its size check and read). Byte 0 picks the reader, the rest is the file:
//   0 gait (ismpc.yaml), 1 gamepad, 2 calibration, 3 operator file, 4 motion specification, 5 robot description
//   (robot.yaml; the URDF it names is not loaded), 6 a trajectory's meta.yaml.
// The files a configuration names are resolved against a folder that does not exist: they are missing.
#include "fuzz_support.hpp"
#include "io/text_readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  namespace io = locoman::io;
  const int which = data[0] % 7;
  const std::string_view yaml = locoman::fuzz::text(data + 1, size - 1);
  const std::string folder = "/nonexistent/locoman_fuzz";
  const std::string path = folder + "/config.yaml";
  locoman::fuzz::expectCleanError([&] {
    switch (which) {
      case 0: (void)io::parseGaitConfig(yaml, path); break;
      case 1: (void)io::parseGamepadConfig(yaml, path); break;
      case 2: (void)io::parseCalibrationConfig(yaml, path); break;
      case 3: (void)io::parseOperatorFile(yaml, path); break;
      case 4: (void)io::parseMotionConfig(yaml, path); break;
      case 5: (void)io::parseRobotDescriptionYaml(yaml, path); break;
      default: (void)io::parseTrajectoryMeta(yaml, folder); break;
    }
  });
  return 0;
}
