// The jobs a sweep can run and what their summaries report. The metric lists are the keys the jobs' summary
// writers print (src/apps/gait_commands.cpp, sim::WalkSummary::text, sim::RetargetSummary::text,
// experiment::RunSummary::text, optimise's meta.yaml, qp bench's last line); tests/integration/sweep_test.cpp
// checks the gait list against a real summary key for key, and the sim walk, sim retarget, run and optimise lists
// against real (1 s, 20-knot) runs of those jobs: every metric listed is reported, every key reported is listed
// (optimise's provenance keys aside).
#include <algorithm>

#include "locoman/core/error.hpp"
#include "locoman/sweep/spec.hpp"

namespace locoman::sweep {

namespace {

std::vector<std::string> closedLoopCommon() {
  return {"fell", "com_rms_error_m", "com_max_error_m", "zmp_in_support_share", "cop_margin_min_m",
          "cop_margin_p05_m", "zmp_error_rms_m", "worst_joint_limit_margin_rad", "worst_torque_margin_Nm",
          "worst_servo_effort_ratio", "controller_time_median_us", "controller_time_p99_us",
          "controller_time_max_us", "real_time_factor", "controller_failures"};
}

/// The disturbance lines every closed loop prints (sim::detail::writeDisturbances, RunSummary::text).
std::vector<std::string> disturbances() {
  return {"pushes", "push_impulse_Ns", "input_lost_ticks", "nonfinite_joint_commands"};
}

/// The estimator's lines (sim::writeEstimationSummary), printed only when the configuration has an estimator; the
/// fall's lines only after a fall.
std::vector<std::string> closedLoopOptional() {
  return {"fall_time_s", "fall_reason", "estimator_feedback", "est_base_rms_error_m", "est_base_max_error_m",
          "est_base_final_error_m", "est_base_xy_final_error_m", "est_path_length_m", "est_drift_per_metre",
          "est_base_velocity_rms_error_m_s", "est_com_rms_error_m", "est_com_max_error_m",
          "est_com_velocity_rms_error_m_s", "est_tilt_max_error_rad", "est_yaw_final_error_rad",
          "est_contact_mismatch_ticks", "est_resets", "est_rejected_measurements"};
}

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<JobInfo> makeJobs() {
  std::vector<JobInfo> jobs;
  {
    JobInfo j;
    j.name = "gait";
    j.subcommand = {"gait"};
    j.flags = {"commands", "duration"};
    j.path_flags = {"commands"};
    j.metrics = {"duration_s", "ticks", "footsteps", "solve_time_us.median", "solve_time_us.p99",
                 "solve_time_us.max", "qp_failures", "saturated_ticks", "solver", "tail", "control_samples",
                 "preview_samples"};
    jobs.push_back(j);
  }
  {
    JobInfo j;
    j.name = "sim walk";
    j.subcommand = {"sim", "walk"};
    j.flags = {"commands", "duration"};
    j.path_flags = {"commands"};
    j.metrics = concat({"duration_s", "distance_walked_m", "displacement_m.0", "displacement_m.1",
                        "commanded_unicycle_end.0", "commanded_unicycle_end.1", "commanded_unicycle_end.2",
                        "commanded_path_m", "end_error_m"},
                       concat(concat(closedLoopCommon(), disturbances()), {"gait_qp_failures", "gait_saturations"}));
    j.optional_metrics = closedLoopOptional();
    jobs.push_back(j);
  }
  {
    JobInfo j;
    j.name = "sim retarget";
    j.subcommand = {"sim", "retarget"};
    j.flags = {"recording", "take", "duration"};
    j.path_flags = {"recording"};
    j.metrics = concat({"duration_s"}, concat(concat(closedLoopCommon(), disturbances()),
                                              {"com_retarget_rms_error_m", "stabilizer_saturated_ticks",
                                               "stabilizer_fallbacks", "stabilizer_held", "single_support_time_s",
                                               "foot_releases", "retarget_samples", "retarget_invalid_samples",
                                               "retarget_spikes", "retarget_clamped", "retarget_timeouts"}));
    j.optional_metrics = closedLoopOptional();
    jobs.push_back(j);
  }
  {
    JobInfo j;
    j.name = "run";
    j.subcommand = {"run"};
    j.config_positional = true;
    j.flags = {"duration"};
    // RunSummary::text: no worst_servo_effort_ratio or controller_time_max_us (the runtime's loop does not keep
    // them); the object's lines only with `report: object`; `switch:` lines (one per switch) are a log, not a metric.
    j.metrics = concat({"duration_s", "fell", "com_rms_error_m", "com_max_error_m", "zmp_in_support_share",
                        "cop_margin_min_m", "cop_margin_p05_m", "zmp_error_rms_m", "worst_joint_limit_margin_rad",
                        "worst_torque_margin_Nm", "controller_time_median_us", "controller_time_p99_us",
                        "real_time_factor", "controller_failures"},
                       concat(disturbances(),
                              {"time_in_standing_s", "time_in_walking_s", "time_in_playback_s", "time_in_low_level_s",
                               "switches_accepted", "switches_refused", "low_level_max_waist_drop_m",
                               "low_level_min_torque_margin_Nm", "walked_back_m"}));
    j.optional_metrics = concat(closedLoopOptional(),
                                {"object_max_lift_m", "object_lifted", "object_held_s", "object_held_at_end",
                                 "object_lift_at_end_m", "hand_to_object_max_while_lifted_m"});
    jobs.push_back(j);
  }
  {
    JobInfo j;
    j.name = "optimise";
    j.subcommand = {"optimise"};
    j.config_positional = true;
    j.flags = {"hessian", "max-wall-time", "no-check"};
    j.bool_flags = {"no-check"};
    j.fixed_args = {"--no-plot"};
    // meta.yaml's results (offline::metaYaml); its provenance (motion, command, commit, files, solver options,
    // libraries, seat_box) is not a metric. The cost terms present depend on the motion.
    j.metrics = {"status", "converged", "solver_status", "iterations", "objective", "max_violation", "worst_row",
                 "wall_time_s", "setup_time_s.plan", "setup_time_s.initial_guess", "setup_time_s.build",
                 "initial_guess_max_violation", "problem.knots", "problem.knot_interval", "problem.variables",
                 "problem.constraints", "problem.jacobian_nonzeros", "problem.gauss_newton_hessian_nonzeros"};
    j.optional_metrics = {"cost_terms.acceleration", "cost_terms.posture", "cost_terms.force_rate", "cost_terms.force",
                          "cost_terms.torso_tilt", "cost_terms.swing_tracking", "cost_terms.com_height"};
    jobs.push_back(j);
  }
  {
    JobInfo j;
    j.name = "qp bench";
    j.subcommand = {"qp", "bench"};
    j.has_config = false;
    j.positional_flag = "dir";
    j.flags = {"dir", "solver", "eps", "max-iterations", "time-limit", "reference"};
    j.path_flags = {"dir", "reference"};
    j.summary_on_stdout = true;
    j.metrics = {"solver", "solved", "solved.total", "eps", "shifted_geometric_mean_ms",
                 "shifted_geometric_mean_solved_ms"};
    jobs.push_back(j);
  }
  return jobs;
}

const std::vector<JobInfo>& jobs() {
  static const std::vector<JobInfo> j = makeJobs();
  return j;
}

}  // namespace

const JobInfo& jobInfo(const std::string& name) {
  for (const JobInfo& j : jobs()) {
    if (j.name == name) return j;
  }
  std::string list;
  for (const JobInfo& j : jobs()) list += (list.empty() ? "" : ", ") + j.name;
  throw UnknownNameError("job", name, "unknown job '" + name + "' (expected one of: " + list + ")");
}

std::vector<std::string> jobNames() {
  std::vector<std::string> n;
  for (const JobInfo& j : jobs()) n.push_back(j.name);
  return n;
}

}  // namespace locoman::sweep
