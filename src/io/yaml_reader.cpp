#include "io/yaml_reader.hpp"

#include <algorithm>
#include "locoman/core/file_limits.hpp"
#include "locoman/core/strings.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace locoman::io {

std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(node.size());
    case YAML::NodeType::Map:
      return "a mapping";
    default:
      return "an undefined node";
  }
}

YAML::Node loadYamlFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw ConfigError(path, 0, "", "file does not exist");
  try {
    checkFileSize(path, kMaxConfigBytes, "the YAML file");
  } catch (const ParseError& e) {
    throw ConfigError(path, 0, "", e.what());
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  if (in) text << in.rdbuf();
  if (!in || in.bad()) throw ConfigError(path, 0, "", "file cannot be read");
  return loadYamlText(text.str(), path);
}

YAML::Node loadYamlText(std::string_view text, const std::string& path) {
  try {
    YAML::Node root = YAML::Load(std::string(text));
    if (!root.IsMap()) throw ConfigError(path, 1, "", "expected a mapping at the top level, got " + describe(root));
    return root;
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path, e.mark.line + 1, "", "malformed YAML: " + e.msg);
  }
}

double toNumber(const YAML::Node& node, const std::string& file, const std::string& key_path) {
  const int line = node.Mark().line + 1;
  if (!node.IsScalar()) throw ConfigError(file, line, key_path, "expected a number, got " + describe(node));
  double v = 0.0;
  try {
    v = node.as<double>();
  } catch (const YAML::Exception&) {
    throw ConfigError(file, line, key_path, "expected a number, got " + describe(node));
  }
  if (!std::isfinite(v)) throw ConfigError(file, line, key_path, "expected a finite number, got " + describe(node));
  return v;
}

void requireSchemaVersion(MapReader& root, int supported) {
  const int version = root.integer("schema_version");
  if (version != supported) {
    throw root.error("schema_version", "unsupported schema version " + std::to_string(version) + " (this build reads " +
                                           std::to_string(supported) + ")");
  }
}

MapReader::MapReader(YAML::Node node, std::string file, std::string path, int key_line)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)), key_line_(key_line) {
  if (!node_.IsMap()) {
    throw ConfigError(file_, node_.Mark().line + 1, path_, "expected a mapping, got " + describe(node_));
  }
  // Every key must be a name: YAML allows a mapping or a list as a key (`? [a, b]: 1`), which yaml-cpp cannot
  // convert to a string (a YAML::TypedBadConversion escaped here; found by fuzz_yaml, fuzz/regressions/yaml/).
  for (const auto& kv : node_) {
    if (kv.first.IsMap() || kv.first.IsSequence()) {
      throw ConfigError(file_, kv.first.Mark().line + 1, path_,
                        "expected a key (a name), got " + describe(kv.first) + " as a key");
    }
  }
}

bool MapReader::has(const std::string& key) const {
  known_.insert(key);
  return static_cast<bool>(node_[key]);
}

std::string MapReader::keyPath(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

int MapReader::line() const { return key_line_ > 0 ? key_line_ : node_.Mark().line + 1; }

int MapReader::lineOf(const std::string& key) const {
  const YAML::Node n = node_[key];
  return n ? n.Mark().line + 1 : line();
}

ConfigError MapReader::error(const std::string& key, const std::string& message) const {
  return ConfigError(file_, lineOf(key), keyPath(key), message);
}

ConfigError MapReader::elementError(const std::string& key, size_t index, const std::string& message) const {
  const YAML::Node n = node_[key];
  int l = lineOf(key);
  if (n && n.IsSequence() && index < n.size()) l = n[index].Mark().line + 1;
  return ConfigError(file_, l, keyPath(key) + "[" + std::to_string(index) + "]", message);
}

YAML::Node MapReader::require(const std::string& key) {
  known_.insert(key);
  const YAML::Node n = node_[key];
  if (!n) {
    // A key that is present but unread and one or two edits away is most likely a typo of this one.
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (used_.count(k) == 0 && known_.count(k) == 0 && editDistance(k, key) <= 2) {
        throw ConfigError(file_, kv.first.Mark().line + 1, keyPath(k),
                          "unknown key; did you mean '" + key + "' (a required key that is missing)?");
      }
    }
    std::string present;
    for (const auto& k : keys()) present += (present.empty() ? "" : ", ") + k;
    throw ConfigError(file_, line(), keyPath(key), "missing required key (keys present: " + present + ")");
  }
  used_.insert(key);
  return n;
}

YAML::Node MapReader::raw(const std::string& key) { return require(key); }

double MapReader::number(const std::string& key) { return toNumber(require(key), file_, keyPath(key)); }

double MapReader::number(const std::string& key, double fallback) { return has(key) ? number(key) : fallback; }

double MapReader::positive(const std::string& key) {
  const double v = number(key);
  if (!(v > 0.0)) throw error(key, "expected a positive number, got " + std::to_string(v));
  return v;
}

int MapReader::integer(const std::string& key) {
  const YAML::Node n = require(key);
  try {
    if (n.IsScalar()) return n.as<int>();
  } catch (const YAML::Exception&) {
  }
  throw error(key, "expected an integer, got " + describe(n));
}

bool MapReader::boolean(const std::string& key, bool fallback) {
  if (!has(key)) return fallback;
  const YAML::Node n = require(key);
  try {
    if (n.IsScalar()) return n.as<bool>();
  } catch (const YAML::Exception&) {
  }
  throw error(key, "expected true or false, got " + describe(n));
}

std::string MapReader::string(const std::string& key) {
  const YAML::Node n = require(key);
  if (!n.IsScalar()) throw error(key, "expected a string, got " + describe(n));
  return n.Scalar();
}

std::string MapReader::string(const std::string& key, const std::string& fallback) {
  return has(key) ? string(key) : fallback;
}

std::vector<std::string> MapReader::stringList(const std::string& key) {
  const YAML::Node n = require(key);
  if (!n.IsSequence()) throw error(key, "expected a list of strings, got " + describe(n));
  std::vector<std::string> out;
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) throw elementError(key, i, "expected a string, got " + describe(n[i]));
    out.push_back(n[i].Scalar());
  }
  return out;
}

std::vector<double> MapReader::numberList(const std::string& key, std::optional<size_t> expected_size) {
  const YAML::Node n = require(key);
  if (!n.IsSequence()) throw error(key, "expected a list of numbers, got " + describe(n));
  if (expected_size && n.size() != *expected_size) {
    throw error(key, "expected a list of " + std::to_string(*expected_size) + " numbers, got " +
                         std::to_string(n.size()));
  }
  std::vector<double> out;
  for (size_t i = 0; i < n.size(); ++i) out.push_back(toNumber(n[i], file_, keyPath(key) + "[" + std::to_string(i) + "]"));
  return out;
}

MapReader MapReader::map(const std::string& key) {
  const YAML::Node n = require(key);
  int key_line = 0;
  for (const auto& kv : node_) {
    if (kv.first.as<std::string>() == key) key_line = kv.first.Mark().line + 1;
  }
  return MapReader(n, file_, keyPath(key), key_line);
}

std::optional<MapReader> MapReader::optionalMap(const std::string& key) {
  if (!has(key)) return std::nullopt;
  return map(key);
}

std::vector<std::string> MapReader::keys() const {
  std::vector<std::string> out;
  for (const auto& kv : node_) out.push_back(kv.first.as<std::string>());
  return out;
}

void MapReader::finish(const std::vector<std::string>& also_allowed) const {
  for (const auto& kv : node_) {
    const std::string k = kv.first.as<std::string>();
    if (used_.count(k) != 0) continue;
    if (std::find(also_allowed.begin(), also_allowed.end(), k) != also_allowed.end()) continue;
    std::vector<std::string> known(known_.begin(), known_.end());
    known.insert(known.end(), also_allowed.begin(), also_allowed.end());
    std::string list;
    for (const auto& a : known) list += (list.empty() ? "" : ", ") + a;
    const std::string hint = known.empty() ? std::string() : "; did you mean '" + closestName(k, known) + "'?";
    throw ConfigError(file_, kv.first.Mark().line + 1, keyPath(k),
                      "unknown key (expected one of: " + (list.empty() ? std::string("none") : list) + ")" + hint);
  }
}

}  // namespace locoman::io
