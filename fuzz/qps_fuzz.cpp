// Fuzz target: QPS / SIF quadratic programs (qp::parseQps: what readQps runs on the file's text after its size
// check), then the problem's own consistency check.
#include <string>

#include "fuzz_support.hpp"
#include "locoman/qp/qps_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  locoman::fuzz::expectCleanError(
      [&] { (void)locoman::qp::parseQps(std::string(locoman::fuzz::text(data, size)), "input.qps"); });
  return 0;
}
