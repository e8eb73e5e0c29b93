// Fuzz target: MVNX (XML) recordings (mocap::parseMvnx: tinyxml2 and the reader readMvnx runs after its size check).
#include "fuzz_support.hpp"
#include "locoman/mocap/mvnx_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  locoman::fuzz::expectCleanError(
      [&] { (void)locoman::mocap::parseMvnx(locoman::fuzz::text(data, size), "input.mvnx"); });
  return 0;
}
