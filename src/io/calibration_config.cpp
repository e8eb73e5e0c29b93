#include "locoman/io/calibration_config.hpp"

#include <filesystem>
#include <stdexcept>

#include "io/yaml_reader.hpp"
#include "io/text_readers.hpp"

namespace locoman::io {
namespace {

std::string relativeTo(const std::string& file, const std::string& target) {
  std::filesystem::path p(target);
  if (p.is_relative()) p = std::filesystem::path(file).parent_path() / p;
  return p.lexically_normal().string();
}

}  // namespace

namespace {
CalibrationConfig fromYaml(const YAML::Node& node, const std::string& path);
}  // namespace

CalibrationConfig loadCalibrationConfig(const std::string& path) {
  return fromYaml(loadYamlFile(path), path);
}

CalibrationConfig parseCalibrationConfig(std::string_view yaml, const std::string& path) {
  return fromYaml(loadYamlText(yaml, path), path);
}

namespace {

CalibrationConfig fromYaml(const YAML::Node& node, const std::string& path) {
  MapReader root(node, path, "");
  requireSchemaVersion(root, kCalibrationSchemaVersion);
  CalibrationConfig c;
  c.source_file = path;
  c.robot_file = relativeTo(path, root.string("robot"));
  c.retargeting_file = relativeTo(path, root.string("retargeting"));
  calibration::CalibrationSettings& s = c.settings;
  {
    MapReader d = root.map("data");
    s.frame_rate = d.positive("frame_rate");
    if (d.has("first_sample")) {
      s.first_sample = d.integer("first_sample");
      if (s.first_sample < 0) throw d.error("first_sample", "expected an index >= 0");
    }
    s.latch_window = d.number("latch_window");
    if (s.latch_window < 0.0) throw d.error("latch_window", "expected a number >= 0");
    s.skip = d.number("skip");
    if (s.skip < 0.0) throw d.error("skip", "expected a number >= 0");
    d.finish();
  }
  {
    MapReader f = root.map("fit");
    const std::string loss = f.string("loss");
    if (!calibration::parseLoss(loss, s.loss)) {
      throw f.error("loss", "expected cauchy, huber or least_squares, got '" + loss + "'");
    }
    s.loss_scale = f.positive("loss_scale");
    s.residual_sigma = f.positive("residual_sigma");
    s.robust_scale = f.boolean("robust_scale", true);
    s.min_residual_sigma = f.positive("min_residual_sigma");
    s.rigidity_factor = f.number("rigidity_factor");
    if (s.rigidity_factor < 0.0) throw f.error("rigidity_factor", "expected a number >= 0 (0: no rigidity screening)");
    s.prior_sigma = f.positive("prior_sigma");
    s.offsets = f.boolean("offsets", true);
    s.offset_sigma = f.positive("offset_sigma");
    s.joint_offsets = f.boolean("joint_offsets", false);
    s.joint_offset_sigma = f.positive("joint_offset_sigma");
    const std::vector<double> bounds = f.numberList("bounds", 2);
    s.lower = bounds[0];
    s.upper = bounds[1];
    if (!(s.lower > 0.0) || !(s.upper > s.lower)) throw f.error("bounds", "expected [lower, upper] with 0 < lower < upper");
    s.max_iterations = f.integer("max_iterations");
    if (s.max_iterations < 1) throw f.error("max_iterations", "expected an integer >= 1");
    s.function_tolerance = f.positive("function_tolerance");
    f.finish();
  }
  {
    MapReader u = root.map("uncertainty");
    s.max_sigma = u.positive("max_sigma");
    s.min_motion = u.number("min_motion");
    if (s.min_motion < 0.0) throw u.error("min_motion", "expected a number >= 0");
    s.prior_dominated = u.positive("prior_dominated");
    s.min_reciprocal_condition = u.positive("min_reciprocal_condition");
    s.bootstrap_resamples = u.integer("bootstrap_resamples");
    if (s.bootstrap_resamples < 0 || s.bootstrap_resamples == 1) {
      throw u.error("bootstrap_resamples", "expected 0 (no bootstrap) or an integer >= 2");
    }
    s.bootstrap_block = u.positive("bootstrap_block");
    const int seed = u.integer("seed");
    if (seed < 0) throw u.error("seed", "expected an integer >= 0");
    s.seed = static_cast<std::uint64_t>(seed);
    s.threads = u.integer("threads");
    if (s.threads < 1) throw u.error("threads", "expected an integer >= 1");
    u.finish();
  }
  {
    MapReader g = root.map("segments");
    auto& h = s.segments;
    h.position_sigma = g.positive("position_sigma");
    h.huber = g.positive("huber");
    h.symmetry_sigma = g.number("symmetry_sigma");
    if (h.symmetry_sigma < 0.0) throw g.error("symmetry_sigma", "expected a number >= 0");
    h.integrity_rms = g.positive("integrity_rms");
    h.max_frames = g.integer("max_frames");
    if (h.max_frames < 10) throw g.error("max_frames", "expected an integer >= 10");
    h.reference_window = g.positive("reference_window");
    g.finish();
  }
  {
    MapReader r = root.map("robot_chains");
    for (int k = 0; k < calibration::kNumChains - 1; ++k) {
      const std::string key(calibration::kChainNames[static_cast<size_t>(k)]);
      s.robot_chain_frames[static_cast<size_t>(k)] = r.stringList(key);
      if (s.robot_chain_frames[static_cast<size_t>(k)].size() < 2) throw r.error(key, "expected at least 2 frames");
    }
    r.finish();
  }
  root.finish();
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, 0, "", e.what());
  }
  return c;
}

}  // namespace

}  // namespace locoman::io
