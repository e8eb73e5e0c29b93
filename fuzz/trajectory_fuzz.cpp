// Fuzz target: pre-optimised trajectory files (trajectory::parseTrajectoryCsv: what readTrajectoryCsv runs on the
// opened file after its size check).
#include "fuzz_support.hpp"
#include "locoman/trajectory/trajectory.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  locoman::fuzz::expectCleanError([&] {
    std::istringstream in(std::string(locoman::fuzz::text(data, size)));
    (void)locoman::trajectory::parseTrajectoryCsv(in, "trajectory.csv");
  });
  return 0;
}
