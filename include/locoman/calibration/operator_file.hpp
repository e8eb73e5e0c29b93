#pragma once
/// \file
/// \brief What an operator file (problems/<robot>/operators/NAME.yaml, written by `locoman calibrate`) holds: the
/// calibrated ratios with their uncertainty and identifiability, the fit's quality and the provenance. Plain data;
/// locoman::io reads and writes it (include/locoman/io/operator_file.hpp), and the retargeting configuration can
/// name such a file instead of typed ratios.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "locoman/calibration/calibration.hpp"
#include "locoman/calibration/chains.hpp"

namespace locoman::calibration {

struct OperatorRatio {
  double value = 0.0;            ///< the estimate (for a chain not identified: the refused estimate)
  double sigma = 0.0;            ///< analytic, scaled by the reduced chi-square
  double sigma_bootstrap = 0.0;  ///< NaN without the bootstrap
  double static_ratio = 0.0;     ///< robot / human chain length (YAML key `static`)
  double closed_form = 0.0;      ///< the independent closed-form check
  bool identified = false;
  std::string reason;            ///< when not identified
  double residual_rms = 0.0;     ///< m
  double outlier_share = 0.0;
  double human_length = 0.0;     ///< m
  double robot_length = 0.0;     ///< m
};

struct OperatorFile {
  std::string name;            ///< the operator
  std::string recording;       ///< as given on the command line
  int take = 0;
  std::string data_hash;       ///< recordingHash()
  std::string commit;          ///< buildCommit()
  std::string date;            ///< UTC, ISO 8601
  std::string loss;            ///< toString(Loss)
  /// retarget::toString(ChainOrigin): the vectors the ratios scale (a file without the key: "waist", the only
  /// definition before it was written)
  std::string chain_origin = "limb_root";
  std::array<OperatorRatio, kNumChains> ratios{};
  Eigen::Matrix<double, kNumChains, kNumChains> correlation =
      Eigen::Matrix<double, kNumChains, kNumChains>::Identity();  ///< analytic
  Eigen::Matrix<double, kNumChains, kNumChains> bootstrap_correlation =
      Eigen::Matrix<double, kNumChains, kNumChains>::Identity();
  double outlier_share = 0.0;
  int frames_used = 0;
  int samples_total = 0;
  int samples_dropped = 0;     ///< invalid and frozen
  bool segments_rigid = true;  ///< Stage H's integrity check
  double segment_residual_rms = 0.0;  ///< m, Stage H's worst
  std::array<int, kNumChains> ratio_line{};  ///< filled by the reader: the line of each ratio's entry
  [[nodiscard]] const OperatorRatio& operator[](Chain c) const { return ratios[static_cast<size_t>(index(c))]; }
};

/// \brief The file's content from a calibration result and its provenance (date: now, UTC).
[[nodiscard]] OperatorFile makeOperatorFile(const CalibrationResult& result, const std::string& name,
                                            const std::string& recording, int take, const std::string& data_hash);

}  // namespace locoman::calibration
