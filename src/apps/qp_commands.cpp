// `locoman qp ...`: solve one QPS file, or benchmark a folder of them.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "apps/commands.hpp"
#include "locoman/core/error.hpp"
#include "locoman/qp/qps_reader.hpp"
#include "locoman/qp/solver.hpp"

namespace locoman::apps {

namespace {

struct QpOptions {
  std::string file;
  std::string dir;
  std::string solver = "ipm";
  double eps = 1e-6;
  int max_iterations = 200;
  double time_limit = 60.0;
  std::string csv;
  std::string reference;
};

qp::Settings settingsFor(const QpOptions& o) {
  qp::Settings s;
  s.eps_abs = s.eps_rel = s.eps_gap_abs = s.eps_gap_rel = o.eps;
  s.max_iterations = o.max_iterations;
  s.time_limit = o.time_limit;
  return s;
}

struct Outcome {
  qp::Status status = qp::Status::kInvalidInput;
  qp::Info info;
  double time_ms = 0.0;
};

Outcome solveOne(const qp::Problem& p, const QpOptions& o) {
  auto solver = qp::makeSolver(o.solver);
  Outcome out;
  const auto t0 = std::chrono::steady_clock::now();
  out.status = solver->setup(p, settingsFor(o));
  if (out.status != qp::Status::kInvalidInput) out.status = solver->solve(p);
  out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  out.info = solver->info();
  out.info.status = out.status;
  return out;
}

int runSolve(const QpOptions& o) {
  const qp::Problem p = qp::readQps(o.file);
  const Outcome r = solveOne(p, o);
  std::printf("status=%s objective=%.10g iterations=%d time_ms=%.3f primal_residual=%.3g dual_residual=%.3g\n",
              qp::toString(r.status), r.info.objective, r.info.iterations, r.time_ms, r.info.primal_residual,
              r.info.dual_residual);
  if (r.status == qp::Status::kInvalidInput) return kExitBadInput;
  return r.status == qp::Status::kSolved ? kExitOk : kExitFailed;
}

// Reference objectives: a CSV with columns name,...,opt_objective (the Maros-Meszaros table format).
std::map<std::string, double> readReference(const std::string& path) {
  std::map<std::string, double> out;
  std::ifstream f(path);
  if (!f) throw ParseError(path, 0, "cannot open the reference CSV");
  std::string line;
  std::getline(f, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string h;
    while (std::getline(ss, h, ',')) header.push_back(h);
  }
  const auto name_col = std::find(header.begin(), header.end(), "name") - header.begin();
  const auto obj_col = std::find(header.begin(), header.end(), "opt_objective") - header.begin();
  if (name_col >= static_cast<long>(header.size()) || obj_col >= static_cast<long>(header.size())) {
    throw ParseError(path, 1, "expected columns 'name' and 'opt_objective' in the header, got '" + line + "'");
  }
  int n = 1;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (cells.size() != header.size()) {
      throw ParseError(path, n, "expected " + std::to_string(header.size()) + " cells, got " + std::to_string(cells.size()));
    }
    try {
      out[cells[name_col]] = std::stod(cells[obj_col]);
    } catch (const std::exception&) {
      throw ParseError(path, n, "opt_objective '" + cells[obj_col] + "' is not a number");
    }
  }
  return out;
}

int runBench(const QpOptions& o) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(o.dir)) throw ConfigError(o.dir, 0, "", "not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(o.dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".SIF" || ext == ".sif" || ext == ".QPS" || ext == ".qps") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::string ref_path = o.reference;
  if (ref_path.empty()) {
    for (const auto& e : fs::directory_iterator(o.dir)) {
      if (e.path().extension() == ".csv") ref_path = e.path().string();
    }
  }
  const auto reference = ref_path.empty() ? std::map<std::string, double>{} : readReference(ref_path);
  const std::string csv_path = o.csv.empty() ? "qp_bench_" + o.solver + ".csv" : o.csv;
  std::ofstream csv(csv_path);
  if (!csv) throw Error("cannot write '" + csv_path + "'");
  csv << "name,status,objective,reference,iterations,time_ms,primal_residual,dual_residual,accepted\n";
  int accepted = 0;
  double log_sum = 0.0, log_sum_solved = 0.0;
  constexpr double kShiftMs = 10.0;
  for (const auto& f : files) {
    const std::string name = f.stem().string();
    qp::Problem p;
    Outcome r;
    try {
      p = qp::readQps(f.string());
      r = solveOne(p, o);
    } catch (const Error& e) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
      r.status = qp::Status::kInvalidInput;
    }
    const auto it = reference.find(name);
    const double ref = it == reference.end() ? std::nan("") : it->second;
    // Accepted: status solved, objective within eps relative of the reference (absolute below 1), residuals
    // within tolerance (checked by the solver on the unscaled problem).
    bool ok = r.status == qp::Status::kSolved;
    if (ok && std::isfinite(ref)) ok = std::abs(r.info.objective - ref) <= o.eps * std::max(1.0, std::abs(ref));
    if (ok) ++accepted;
    // Failures count with the time limit, as in the qpbenchmark convention.
    const double t = ok ? r.time_ms : o.time_limit * 1e3;
    log_sum += std::log(t + kShiftMs);
    if (ok) log_sum_solved += std::log(r.time_ms + kShiftMs);
    csv << name << "," << qp::toString(r.status) << "," << r.info.objective << "," << ref << "," << r.info.iterations
        << "," << r.time_ms << "," << r.info.primal_residual << "," << r.info.dual_residual << "," << (ok ? 1 : 0)
        << "\n";
    std::printf("%-10s %-18s obj %-16.9g ref %-16.9g it %4d %10.2f ms%s\n", name.c_str(), qp::toString(r.status),
                r.info.objective, ref, r.info.iterations, r.time_ms, ok ? "" : "  <-- not accepted");
    std::fflush(stdout);
  }
  const double sgm = files.empty() ? 0.0 : std::exp(log_sum / files.size()) - kShiftMs;
  const double sgm_solved = accepted == 0 ? 0.0 : std::exp(log_sum_solved / accepted) - kShiftMs;
  std::printf("solver=%s solved=%d/%zu eps=%g shifted_geometric_mean_ms=%.3f (shift %.0f ms, failures counted at the "
              "%.0f s limit) shifted_geometric_mean_solved_ms=%.3f csv=%s\n",
              o.solver.c_str(), accepted, files.size(), o.eps, sgm, kShiftMs, o.time_limit, sgm_solved, csv_path.c_str());
  return kExitOk;
}

}  // namespace

void addQpCommands(CLI::App& app, Job& job) {
  auto opt = std::make_shared<QpOptions>();
  CLI::App* qp = app.add_subcommand("qp", "Solve quadratic programs (QPS files) with locoman's solvers");
  qp->require_subcommand(1);
  std::string names;
  for (auto n : qp::solverNames()) names += (names.empty() ? "" : "|") + std::string(n);

  CLI::App* solve = qp->add_subcommand("solve", "Solve one QPS file and print one line of results");
  solve->add_option("file", opt->file, "QPS / SIF file")->required()->check(CLI::ExistingFile);
  solve->add_option("--solver", opt->solver, "Solver: " + names)->capture_default_str();
  solve->add_option("--eps", opt->eps, "Absolute and relative tolerance (primal, dual, gap)")->capture_default_str()
      ->check(CLI::PositiveNumber);
  solve->add_option("--max-iterations", opt->max_iterations, "Iteration limit")->capture_default_str()
      ->check(CLI::PositiveNumber);
  solve->add_option("--time-limit", opt->time_limit, "Time limit in seconds")->capture_default_str()
      ->check(CLI::PositiveNumber);
  solve->callback([&job, opt] { job = [opt] { return runSolve(*opt); }; });

  CLI::App* bench = qp->add_subcommand("bench", "Solve every QPS/SIF file of a folder; write a CSV and a summary");
  bench->add_option("dir", opt->dir, "Folder of .SIF/.QPS files (and a CSV of reference objectives)")->required();
  bench->add_option("--solver", opt->solver, "Solver: " + names)->capture_default_str();
  bench->add_option("--eps", opt->eps, "Tolerance; also the relative objective accuracy required")
      ->capture_default_str()->check(CLI::PositiveNumber);
  bench->add_option("--max-iterations", opt->max_iterations, "Iteration limit per problem")->capture_default_str();
  bench->add_option("--time-limit", opt->time_limit, "Time limit per problem in seconds")->capture_default_str();
  bench->add_option("--csv", opt->csv, "Output CSV (default qp_bench_<solver>.csv)");
  bench->add_option("--reference", opt->reference, "Reference CSV (default: the .csv file in the folder)");
  bench->callback([&job, opt] { job = [opt] { return runBench(*opt); }; });
}

}  // namespace locoman::apps
