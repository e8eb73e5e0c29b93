#pragma once
/// \file
/// \brief Writes and strictly reads operator files (calibration::OperatorFile, written by `locoman calibrate` to
/// problems/<robot>/operators/NAME.yaml). Errors are ConfigErrors with file, line and key path.

#include <string>

#include "locoman/calibration/operator_file.hpp"

namespace locoman::io {

inline constexpr int kOperatorSchemaVersion = 1;

/// \brief Writes the file (creating its folder). \throws locoman::Error when it cannot be written.
void writeOperatorFile(const std::string& path, const calibration::OperatorFile& file);

/// \brief Reads it; every key is checked (unknown, missing, mistyped, out of range). A missing bootstrap is null.
[[nodiscard]] calibration::OperatorFile readOperatorFile(const std::string& path);

}  // namespace locoman::io
