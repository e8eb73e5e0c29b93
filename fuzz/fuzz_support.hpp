#pragma once
/// \file
/// \brief Shared by the fuzz targets. Each parser but the URDF's has an in-memory entry point (parseX from a string
/// or a stream), which its file reader calls after the size check and the read: the fuzzed code is the shipped
/// code, and an input costs no file system round trip. The URDF target writes a scratch file (DART's loader reads
/// one; see urdf_fuzz.cpp). The project's own errors (locoman::Error and its subclasses: the "clear
/// error" of a malformed file) are expected and swallowed; any other exception escapes and is reported by libFuzzer
/// (or the replay driver) as a finding.

#include <cstddef>
#include <cstdint>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

#include "locoman/core/error.hpp"

namespace locoman::fuzz {

/// \brief Writes the input to $TMPDIR/locoman_fuzz_<pid>/name (a private scratch file) and returns its path.
inline std::filesystem::path inputFile(const char* name, const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
                              ("locoman_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  const std::filesystem::path p = dir / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p;
}

/// \brief The input as text.
inline std::string_view text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// \brief Runs f; a locoman::Error is the expected outcome for a malformed input.
template <class F>
void expectCleanError(F&& f) {
  try {
    f();
  } catch (const locoman::Error& e) {
    // A clear error must say something.
    if (std::string_view(e.what()).empty()) std::abort();
  }
}

}  // namespace locoman::fuzz
