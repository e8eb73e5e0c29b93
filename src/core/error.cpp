#include "locoman/core/error.hpp"

namespace locoman {
namespace {
std::string formatConfigError(const std::string& file, int line, const std::string& key_path,
                              const std::string& message) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  out += ": ";
  if (!key_path.empty()) out += key_path + ": ";
  out += message;
  return out;
}
}  // namespace

ConfigError::ConfigError(std::string file, int line, std::string key_path, const std::string& message)
    : Error(formatConfigError(file, line, key_path, message)),
      file_(std::move(file)),
      line_(line),
      key_path_(std::move(key_path)),
      message_(message) {}

}  // namespace locoman
