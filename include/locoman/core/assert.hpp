#pragma once
/// \file
/// \brief Contract checks for debug builds (LOCOMAN_ASSERT) and always-on checks (LOCOMAN_CHECK).

#include <cstdio>
#include <cstdlib>

#define LOCOMAN_CHECK(cond, msg)                                                               \
  do {                                                                                         \
    if (!(cond)) {                                                                             \
      std::fprintf(stderr, "%s:%d: check failed: %s: %s\n", __FILE__, __LINE__, #cond, (msg)); \
      std::abort();                                                                            \
    }                                                                                          \
  } while (false)

#ifdef NDEBUG
#define LOCOMAN_ASSERT(cond, msg) ((void)0)
#else
#define LOCOMAN_ASSERT(cond, msg) LOCOMAN_CHECK(cond, msg)
#endif
