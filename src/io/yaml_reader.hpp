#pragma once
// Private: strict YAML reading with file, line and key-path in every error. yaml-cpp stays out of public headers.

#include <yaml-cpp/yaml.h>

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/core/error.hpp"

namespace locoman::io {

/// \brief Loads a YAML file; malformed YAML or a missing file is a ConfigError with the line.
YAML::Node loadYamlFile(const std::string& path);
/// What loadYamlFile does with the file's text once read (size-checked): the YAML parse and the top-level check,
/// the errors naming `path` (the in-memory entry point of the readers, and of their fuzz target).
YAML::Node loadYamlText(std::string_view text, const std::string& path);

/// \brief A mapping being read. Every key must be consumed before finish(): unknown keys are errors.
class MapReader {
 public:
  /// \param key_line 1-based line of the key that holds this mapping (0: the mapping's own line)
  MapReader(YAML::Node node, std::string file, std::string path, int key_line = 0);

  [[nodiscard]] bool has(const std::string& key) const;
  [[nodiscard]] double number(const std::string& key);
  [[nodiscard]] double number(const std::string& key, double fallback);
  [[nodiscard]] double positive(const std::string& key);
  [[nodiscard]] int integer(const std::string& key);
  [[nodiscard]] bool boolean(const std::string& key, bool fallback);
  [[nodiscard]] std::string string(const std::string& key);
  [[nodiscard]] std::string string(const std::string& key, const std::string& fallback);
  [[nodiscard]] std::vector<std::string> stringList(const std::string& key);
  [[nodiscard]] std::vector<double> numberList(const std::string& key, std::optional<size_t> expected_size = {});
  [[nodiscard]] MapReader map(const std::string& key);
  [[nodiscard]] std::optional<MapReader> optionalMap(const std::string& key);
  /// \brief The keys of the mapping (for maps keyed by user names, e.g. joint names).
  [[nodiscard]] std::vector<std::string> keys() const;
  /// \brief Marks a key as read and returns its raw node.
  [[nodiscard]] YAML::Node raw(const std::string& key);

  /// \brief Throws for every key that was not read.
  void finish(const std::vector<std::string>& also_allowed = {}) const;

  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] int line() const;                               ///< 1-based line of the mapping
  [[nodiscard]] int lineOf(const std::string& key) const;       ///< 1-based line of a key's value
  [[nodiscard]] std::string keyPath(const std::string& key) const;
  [[nodiscard]] ConfigError error(const std::string& key, const std::string& message) const;
  /// \brief Error at element `index` of the list under `key`.
  [[nodiscard]] ConfigError elementError(const std::string& key, size_t index, const std::string& message) const;

 private:
  YAML::Node require(const std::string& key);
  YAML::Node node_;
  std::string file_;
  std::string path_;
  int key_line_ = 0;
  std::set<std::string> used_;
  mutable std::set<std::string> known_;  // every key this reader asked for
};

/// \brief Reads `schema_version` and throws unless it equals `supported`.
void requireSchemaVersion(MapReader& root, int supported);

/// \brief Converts a scalar node to a finite double, or throws a ConfigError at that node.
double toNumber(const YAML::Node& node, const std::string& file, const std::string& key_path);
std::string describe(const YAML::Node& node);

}  // namespace locoman::io
