// Fuzz target: the gait's velocity-command CSVs `t,vx,vy,omega` (io::parseCommands: what io::readCommands runs on
// the opened file after its size check).
#include "fuzz_support.hpp"
#include "io/commands.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  locoman::fuzz::expectCleanError([&] {
    std::istringstream in(std::string(locoman::fuzz::text(data, size)));
    (void)locoman::io::parseCommands(in, "commands.csv");
  });
  return 0;
}
