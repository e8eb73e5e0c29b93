#pragma once
/// \file
/// \brief Exceptions of locoman's non-real-time code (loading, configuration, offline solvers).
///
/// Online code never throws: it reports statuses. Configure-time and I/O code throws the types below, whose
/// messages say what went wrong, where, what was expected and what was found.

#include <stdexcept>
#include <string>

namespace locoman {

/// \brief Base of every exception locoman throws on purpose.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// \brief A configuration file is malformed or inconsistent.
///
/// Carries the file, the 1-based line (0 when unknown) and the key path (`frames.left_sole`). `what()` is
/// `"<file>:<line>: <key path>: <message>"`.
class ConfigError : public Error {
 public:
  ConfigError(std::string file, int line, std::string key_path, const std::string& message);
  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  [[nodiscard]] int line() const noexcept { return line_; }
  [[nodiscard]] const std::string& keyPath() const noexcept { return key_path_; }
  [[nodiscard]] const std::string& message() const noexcept { return message_; }

 private:
  std::string file_;
  int line_;
  std::string key_path_;
  std::string message_;
};

/// \brief A data file (QPS, CSV, recording) is malformed. `what()` is `"<file>:<line>: <message>"`.
class ParseError : public Error {
 public:
  ParseError(std::string file, int line, const std::string& message)
      : Error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + message),
        file_(std::move(file)),
        line_(line) {}
  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  [[nodiscard]] int line() const noexcept { return line_; }

 private:
  std::string file_;
  int line_;
};

/// \brief A robot model file (URDF) cannot be read or is inconsistent.
class ModelError : public Error {
 public:
  explicit ModelError(const std::string& message) : Error(message) {}
};

/// \brief A name (joint, frame, link) that the robot model does not have.
///
/// `kind()` is "joint" or "frame"; `name()` the name asked for.
class UnknownNameError : public Error {
 public:
  UnknownNameError(std::string kind, std::string name, const std::string& message)
      : Error(message), kind_(std::move(kind)), name_(std::move(name)) {}
  [[nodiscard]] const std::string& kind() const noexcept { return kind_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  std::string kind_;
  std::string name_;
};

}  // namespace locoman
