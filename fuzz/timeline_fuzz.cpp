// Fuzz target: operator timelines, the command CSVs `t,vx,vy,omega[,event]` (input::parseTimeline: what
// readTimeline runs on the opened file after its size check), configured against a primitive list and read over
// the script's span as the runtime does.
#include "fuzz_support.hpp"
#include "locoman/control/operator_input.hpp"
#include "locoman/input/timeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  locoman::fuzz::expectCleanError([&] {
    std::istringstream in(std::string(locoman::fuzz::text(data, size)));
    const locoman::input::TimelineScript script = locoman::input::parseTimeline(in, "timeline.csv");
    locoman::input::ScriptedTimeline timeline(script, {"foot_spread_left", "return_home_left"});
    locoman::control::OperatorInput op;
    const double end = timeline.endTime();
    for (int k = 0; k <= 64; ++k) timeline.read(end * k / 64.0, op);
  });
  return 0;
}
