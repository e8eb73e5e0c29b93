#include "locoman/io/operator_file.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "io/yaml_reader.hpp"
#include "io/text_readers.hpp"
#include "locoman/core/error.hpp"

namespace locoman::io {
namespace {

using calibration::Chain;
using calibration::kChains;
using calibration::kNumChains;

void number(YAML::Emitter& out, double v) {
  if (std::isfinite(v)) {
    out << v;
  } else {
    out << YAML::Null;
  }
}

void matrix(YAML::Emitter& out, const Eigen::Matrix<double, kNumChains, kNumChains>& m) {
  out << YAML::BeginSeq;
  for (int a = 0; a < kNumChains; ++a) {
    out << YAML::Flow << YAML::BeginSeq;
    for (int b = 0; b < kNumChains; ++b) number(out, m(a, b));
    out << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}

// A number, or NaN for null.
double nullableNumber(MapReader& r, const std::string& key) {
  const YAML::Node n = r.raw(key);
  if (n.IsNull()) return std::numeric_limits<double>::quiet_NaN();
  return toNumber(n, r.file(), r.keyPath(key));
}

Eigen::Matrix<double, kNumChains, kNumChains> readMatrix(MapReader& r, const std::string& key, bool nullable) {
  const YAML::Node n = r.raw(key);
  const std::string path = r.keyPath(key);
  if (!n.IsSequence() || n.size() != static_cast<size_t>(kNumChains)) {
    throw r.error(key, "expected a list of " + std::to_string(kNumChains) + " rows, got " + describe(n));
  }
  Eigen::Matrix<double, kNumChains, kNumChains> m;
  for (int a = 0; a < kNumChains; ++a) {
    const YAML::Node row = n[static_cast<size_t>(a)];
    const std::string rp = path + "[" + std::to_string(a) + "]";
    if (!row.IsSequence() || row.size() != static_cast<size_t>(kNumChains)) {
      throw ConfigError(r.file(), row.Mark().line + 1, rp,
                        "expected a row of " + std::to_string(kNumChains) + " numbers, got " + describe(row));
    }
    for (int b = 0; b < kNumChains; ++b) {
      const YAML::Node v = row[static_cast<size_t>(b)];
      const std::string vp = rp + "[" + std::to_string(b) + "]";
      if (nullable && v.IsNull()) {
        m(a, b) = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      m(a, b) = toNumber(v, r.file(), vp);
      if (m(a, b) < -1.0 - 1e-9 || m(a, b) > 1.0 + 1e-9) {
        throw ConfigError(r.file(), v.Mark().line + 1, vp, "a correlation must lie in [-1, 1], got " + std::to_string(m(a, b)));
      }
    }
  }
  return m;
}

}  // namespace

void writeOperatorFile(const std::string& path, const calibration::OperatorFile& f) {
  YAML::Emitter out;
  out.SetDoublePrecision(6);
  out << YAML::BeginMap;
  out << YAML::Key << "schema_version" << YAML::Value << kOperatorSchemaVersion;
  out << YAML::Key << "operator" << YAML::Value << f.name;
  out << YAML::Key << "recording" << YAML::Value << f.recording;
  out << YAML::Key << "take" << YAML::Value << f.take;
  out << YAML::Key << "date" << YAML::Value << f.date;
  out << YAML::Key << "loss" << YAML::Value << f.loss;
  out << YAML::Key << "chain_origin" << YAML::Value << f.chain_origin;
  out << YAML::Key << "ratios" << YAML::Value << YAML::BeginMap;
  for (const Chain c : kChains) {
    const calibration::OperatorRatio& r = f[c];
    out << YAML::Key << std::string(calibration::name(c)) << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "value" << YAML::Value;
    number(out, r.value);
    out << YAML::Key << "sigma" << YAML::Value;
    number(out, r.sigma);
    out << YAML::Key << "sigma_bootstrap" << YAML::Value;
    number(out, r.sigma_bootstrap);
    out << YAML::Key << "static" << YAML::Value;
    number(out, r.static_ratio);
    out << YAML::Key << "identified" << YAML::Value << r.identified;
    if (!r.identified) out << YAML::Key << "reason" << YAML::Value << YAML::DoubleQuoted << r.reason;
    out << YAML::Key << "closed_form" << YAML::Value;
    number(out, r.closed_form);
    out << YAML::Key << "outlier_share" << YAML::Value << r.outlier_share;
    out << YAML::Key << "human_length" << YAML::Value << r.human_length;
    out << YAML::Key << "robot_length" << YAML::Value << r.robot_length;
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  out << YAML::Key << "correlations" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "chains" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const Chain c : kChains) out << std::string(calibration::name(c));
  out << YAML::EndSeq;
  out << YAML::Key << "analytic" << YAML::Value;
  matrix(out, f.correlation);
  out << YAML::Key << "bootstrap" << YAML::Value;
  matrix(out, f.bootstrap_correlation);
  out << YAML::EndMap;
  out << YAML::Key << "residual_rms" << YAML::Value << YAML::BeginMap;
  for (const Chain c : kChains) out << YAML::Key << std::string(calibration::name(c)) << YAML::Value << f[c].residual_rms;
  out << YAML::EndMap;
  out << YAML::Key << "outlier_share" << YAML::Value << f.outlier_share;
  out << YAML::Key << "frames_used" << YAML::Value << f.frames_used;
  out << YAML::Key << "samples" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "total" << YAML::Value
      << f.samples_total << YAML::Key << "dropped" << YAML::Value << f.samples_dropped << YAML::EndMap;
  out << YAML::Key << "segments" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "rigid"
      << YAML::Value << f.segments_rigid << YAML::Key << "worst_residual_rms" << YAML::Value
      << f.segment_residual_rms << YAML::EndMap;
  out << YAML::Key << "data_hash" << YAML::Value << f.data_hash;
  out << YAML::Key << "commit" << YAML::Value << f.commit;
  out << YAML::EndMap;
  const std::filesystem::path p(path);
  std::error_code ec;
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path(), ec);
  std::ofstream file(path);
  if (!file) throw Error("cannot write operator file '" + path + "'");
  file << "# Operator limb-length ratios (robot / human) for the Cartesian retargeting, written by `locoman calibrate`.\n"
          "# value +- sigma (Ceres covariance, scaled by the reduced chi-square) and sigma_bootstrap (block bootstrap);\n"
          "# static: the robot / human chain-length ratio (the prior); identified: false with the reason where the\n"
          "# recording does not determine a ratio. Units: m. Name this file in a retargeting configuration as\n"
          "# limb_ratios: {operator: <this file>}. Do not edit by hand: re-run the calibration.\n";
  file << out.c_str() << "\n";
  if (!file) throw Error("cannot write operator file '" + path + "'");
}

namespace {
calibration::OperatorFile fromYaml(const YAML::Node& node, const std::string& path);
}  // namespace

calibration::OperatorFile readOperatorFile(const std::string& path) {
  return fromYaml(loadYamlFile(path), path);
}

calibration::OperatorFile parseOperatorFile(std::string_view yaml, const std::string& path) {
  return fromYaml(loadYamlText(yaml, path), path);
}

namespace {

calibration::OperatorFile fromYaml(const YAML::Node& node, const std::string& path) {
  MapReader root(node, path, "");
  requireSchemaVersion(root, kOperatorSchemaVersion);
  calibration::OperatorFile f;
  f.name = root.string("operator");
  f.recording = root.string("recording");
  f.take = root.integer("take");
  f.date = root.string("date");
  f.loss = root.string("loss");
  calibration::Loss loss;
  if (!calibration::parseLoss(f.loss, loss)) throw root.error("loss", "expected cauchy, huber or least_squares, got '" + f.loss + "'");
  // Optional: files written before it scaled the waist -> hand and waist -> foot vectors.
  f.chain_origin = root.string("chain_origin", "waist");
  retarget::ChainOrigin origin;
  if (!retarget::parseChainOrigin(f.chain_origin, origin)) {
    throw root.error("chain_origin", "expected limb_root or waist, got '" + f.chain_origin + "'");
  }
  {
    MapReader ratios = root.map("ratios");
    for (const Chain c : kChains) {
      const std::string key(calibration::name(c));
      MapReader r = ratios.map(key);
      calibration::OperatorRatio& o = f.ratios[static_cast<size_t>(calibration::index(c))];
      f.ratio_line[static_cast<size_t>(calibration::index(c))] = r.line();  // the chain's key
      o.value = r.positive("value");
      o.sigma = r.number("sigma");
      if (o.sigma < 0.0) throw r.error("sigma", "expected a number >= 0");
      o.sigma_bootstrap = nullableNumber(r, "sigma_bootstrap");
      o.static_ratio = r.positive("static");
      o.identified = r.boolean("identified", false);
      if (!r.has("identified")) (void)r.raw("identified");  // required: reports the missing key
      if (!o.identified) {
        o.reason = r.string("reason");
      }
      o.closed_form = nullableNumber(r, "closed_form");
      o.outlier_share = r.number("outlier_share");
      o.human_length = r.positive("human_length");
      o.robot_length = r.positive("robot_length");
      r.finish();
    }
    ratios.finish();
  }
  {
    MapReader cor = root.map("correlations");
    const std::vector<std::string> chains = cor.stringList("chains");
    for (size_t k = 0; k < chains.size() || k < static_cast<size_t>(kNumChains); ++k) {
      if (k >= chains.size() || k >= static_cast<size_t>(kNumChains) || chains[k] != calibration::kChainNames[k]) {
        throw cor.error("chains", "expected [head, left_arm, right_arm, left_leg, right_leg, pelvis_height]");
      }
    }
    f.correlation = readMatrix(cor, "analytic", true);
    f.bootstrap_correlation = readMatrix(cor, "bootstrap", true);
    cor.finish();
  }
  {
    MapReader rms = root.map("residual_rms");
    for (const Chain c : kChains) {
      f.ratios[static_cast<size_t>(calibration::index(c))].residual_rms = rms.number(std::string(calibration::name(c)));
    }
    rms.finish();
  }
  f.outlier_share = root.number("outlier_share");
  f.frames_used = root.integer("frames_used");
  {
    MapReader s = root.map("samples");
    f.samples_total = s.integer("total");
    f.samples_dropped = s.integer("dropped");
    s.finish();
  }
  {
    MapReader s = root.map("segments");
    f.segments_rigid = s.boolean("rigid", true);
    if (!s.has("rigid")) (void)s.raw("rigid");
    f.segment_residual_rms = s.number("worst_residual_rms");
    s.finish();
  }
  f.data_hash = root.string("data_hash");
  f.commit = root.string("commit");
  root.finish();
  return f;
}

}  // namespace

}  // namespace locoman::io
