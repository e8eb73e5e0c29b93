// Fuzz target: Xsens YARP-log recordings (mocap::parseRecording: what readRecording runs on a take's jointAngles/,
// pos/ and COM/ data.log texts once it has read them). The input holds the three texts separated by NUL bytes
// (missing parts: the stream is absent).
#include <string_view>

#include "fuzz_support.hpp"
#include "locoman/mocap/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view rest = locoman::fuzz::text(data, size);
  locoman::mocap::RecordingTexts texts;
  bool more = true;
  for (int i = 0; i < 3 && more; ++i) {
    const std::size_t cut = rest.find('\0');
    const std::string_view part = rest.substr(0, cut);
    if (i == 0) texts.joint_angles = part;
    if (i == 1) texts.pose = part;
    if (i == 2) texts.com = part;
    more = cut != std::string_view::npos;
    if (more) rest = rest.substr(cut + 1);
  }
  locoman::fuzz::expectCleanError([&] { (void)locoman::mocap::parseRecording(texts, "recording", 0); });
  return 0;
}
