#include "locoman/calibration/operator_file.hpp"

#include <chrono>
#include <ctime>

namespace locoman::calibration {

OperatorFile makeOperatorFile(const CalibrationResult& result, const std::string& name, const std::string& recording,
                              int take, const std::string& data_hash) {
  OperatorFile f;
  f.name = name;
  f.recording = recording;
  f.take = take;
  f.data_hash = data_hash;
  f.chain_origin = retarget::toString(result.series.chain_origin);
  f.commit = buildCommit();
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  f.date = buf;
  f.loss = toString(result.loss);
  for (const Chain c : kChains) {
    const ChainEstimate& e = result[c];
    OperatorRatio& r = f.ratios[static_cast<size_t>(index(c))];
    r.value = e.value;
    r.sigma = e.sigma;
    r.sigma_bootstrap = e.sigma_bootstrap;
    r.static_ratio = e.static_ratio;
    r.closed_form = e.closed_form;
    r.identified = e.identified;
    r.reason = e.reason;
    r.residual_rms = e.residual_rms;
    r.outlier_share = e.outlier_share;
    r.human_length = e.human_length;
    r.robot_length = e.robot_length;
  }
  f.correlation = result.correlation;
  f.bootstrap_correlation = result.bootstrap_correlation;
  f.outlier_share = result.outlier_share;
  f.frames_used = result.series.frames();
  f.samples_total = result.series.samples_total;
  f.samples_dropped = result.series.samples_invalid + result.series.samples_frozen;
  f.segments_rigid = result.human.rigid;
  f.segment_residual_rms = result.human.worst_residual_rms;
  return f;
}

}  // namespace locoman::calibration
