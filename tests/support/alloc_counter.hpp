#pragma once
// Counts heap allocations (malloc, calloc, realloc, aligned allocations, and so operator new) made by the calling
// thread while a ScopedAllocationCount is alive. The counting works by interposing malloc in the test executable;
// it is unavailable under AddressSanitizer, which owns malloc (available() is then false).
#include <cstddef>

namespace locoman::testing {

bool allocationCountingAvailable() noexcept;

class ScopedAllocationCount {
 public:
  ScopedAllocationCount() noexcept;
  ~ScopedAllocationCount();
  ScopedAllocationCount(const ScopedAllocationCount&) = delete;
  ScopedAllocationCount& operator=(const ScopedAllocationCount&) = delete;
  [[nodiscard]] std::size_t count() const noexcept;

 private:
  std::size_t start_;
};

}  // namespace locoman::testing
