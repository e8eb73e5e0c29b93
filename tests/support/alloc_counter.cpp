#include "alloc_counter.hpp"

#include <cstdlib>

namespace {
thread_local int g_depth = 0;
thread_local std::size_t g_count = 0;
}  // namespace

#if defined(__SANITIZE_ADDRESS__)
#define LOCOMAN_ALLOC_COUNTING 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define LOCOMAN_ALLOC_COUNTING 0
#endif
#endif
#ifndef LOCOMAN_ALLOC_COUNTING
#define LOCOMAN_ALLOC_COUNTING 1
#endif

#if LOCOMAN_ALLOC_COUNTING
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t size) {
  if (g_depth > 0) ++g_count;
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  if (g_depth > 0) ++g_count;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  if (g_depth > 0) ++g_count;
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  if (g_depth > 0) ++g_count;
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  if (g_depth > 0) ++g_count;
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (g_depth > 0) ++g_count;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif

namespace locoman::testing {

bool allocationCountingAvailable() noexcept { return LOCOMAN_ALLOC_COUNTING != 0; }

ScopedAllocationCount::ScopedAllocationCount() noexcept : start_(g_count) { ++g_depth; }
ScopedAllocationCount::~ScopedAllocationCount() { --g_depth; }
std::size_t ScopedAllocationCount::count() const noexcept { return g_count - start_; }

}  // namespace locoman::testing
