// The offline trajectory optimisation: each committed motion optimised from its specification (plan, keyframes,
// initial guess, Ipopt), with the Gauss-Newton Hessian (the default) and with Ipopt's limited-memory Hessian in the
// same run; Ipopt against NLopt's SLSQP on the reduced weight shift (about 500 variables). The same-run reference:
// one evaluation of the NLP's kinematics done by DART (per knot: CoM, CoM Jacobian and the world Jacobians of the
// soles and the chest on the 213-body URDF), so a row reads "one Ipopt iteration costs R DART kinematics passes".
//
//   build/release/benchmarks/offline_bench                       (all)
//   build/release/benchmarks/offline_bench --benchmark_filter=GaussNewton
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <chrono>

#include "bench_stats.hpp"
#include "locoman/io/motion_config.hpp"
#include "locoman/offline/collocation.hpp"
#include "locoman/offline/optimiser.hpp"
#include "locoman/offline/plan.hpp"
#include "model/robot_model_impl.hpp"

namespace {

using namespace locoman;

std::string spec(const std::string& motion) {
  return std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/motions/" + motion + ".yaml";
}

void optimiseMotion(benchmark::State& state, const std::string& motion, qp::HessianMode mode) {
  io::MotionConfig c = io::loadMotionConfig(spec(motion));
  c.spec.solver.hessian = mode;
  c.spec.solver.max_wall_time = 120.0;
  offline::Provenance prov;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const offline::OptimisationResult r = offline::optimise(c.spec, *c.robot.model, c.robot.description, prov);
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.counters["total_s"] = total;
    state.counters["ipopt_s"] = r.solve.wall_time;
    state.counters["iterations"] = r.solve.iterations;
    state.counters["ms_per_iteration"] = 1e3 * r.solve.wall_time / std::max(1, r.solve.iterations);
    state.counters["converged"] = r.solve.converged() ? 1 : 0;
    state.counters["objective"] = r.solve.objective;
    state.counters["variables"] = r.variables;
  }
}

const char* const kMotions[] = {"foot_spread_left", "foot_spread_right", "return_home_left", "stand_up", "sit_to_stand"};

void registerAll() {
  for (const char* m : kMotions) {
    benchmark::RegisterBenchmark((std::string("BM_Optimise/GaussNewton/") + m).c_str(),
                                 [m](benchmark::State& s) { optimiseMotion(s, m, qp::HessianMode::kGaussNewton); })
        ->Iterations(1)
        ->Unit(benchmark::kSecond);
  }
  for (const char* m : kMotions) {
    benchmark::RegisterBenchmark((std::string("BM_Optimise/LimitedMemory/") + m).c_str(),
                                 [m](benchmark::State& s) { optimiseMotion(s, m, qp::HessianMode::kLimitedMemory); })
        ->Iterations(1)
        ->Unit(benchmark::kSecond);
  }
}

/// The reference: DART computing what one NLP evaluation needs for the 101 knots of the foot spread.
void BM_DartKnotKinematics(benchmark::State& state) {
  const io::MotionConfig c = io::loadMotionConfig(spec("foot_spread_left"));
  const auto& m = *c.robot.model;
  const offline::MotionPlan plan = offline::makePlan(c.spec, m, c.robot.description);
  const Eigen::MatrixXd Q = offline::initialGuess(c.spec, plan, m, c.robot.description);
  auto skel = m.impl().skeleton->cloneSkeleton();
  dart::dynamics::BodyNode* bodies[] = {skel->getBodyNode("l_sole"), skel->getBodyNode("r_sole"),
                                        skel->getBodyNode("chest")};
  std::vector<Eigen::VectorXd> qd;
  for (int k = 0; k < Q.cols(); ++k) {
    Eigen::VectorXd p = skel->getPositions();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(Q(6, k), Q(3, k), Q(4, k), Q(5, k)).normalized().toRotationMatrix();
    T.translation() = Q.col(k).head<3>();
    p.head<6>() = dart::dynamics::FreeJoint::convertToPositions(T);
    for (int j = 0; j < m.nj(); ++j) p[m.impl().dart_dof_of_joint[static_cast<size_t>(j)]] = Q(7 + j, k);
    qd.push_back(p);
  }
  Eigen::MatrixXd J, Jc;
  bench::LatencyRecorder rec;
  for (auto _ : state) {
    rec.start();
    for (const auto& p : qd) {
      skel->setPositions(p);
      Jc = skel->getCOMLinearJacobian();
      for (auto* b : bodies) J = skel->getWorldJacobian(b);
    }
    rec.stop();
    benchmark::DoNotOptimize(J.data());
    benchmark::DoNotOptimize(Jc.data());
  }
  rec.report(state);
  state.counters["knots"] = static_cast<double>(qd.size());
}
BENCHMARK(BM_DartKnotKinematics)->MinTime(2.0)->Unit(benchmark::kMillisecond);

/// One evaluation of the collocation NLP (prepare + constraints + Jacobian + Gauss-Newton Hessian) on the foot
/// spread: what an Ipopt iteration asks of locoman's side.
void BM_NlpEvaluation(benchmark::State& state) {
  const io::MotionConfig c = io::loadMotionConfig(spec("foot_spread_left"));
  const auto& m = *c.robot.model;
  const offline::MotionPlan plan = offline::makePlan(c.spec, m, c.robot.description);
  const Eigen::MatrixXd Q = offline::initialGuess(c.spec, plan, m, c.robot.description);
  offline::Collocation col(m, c.robot.description, c.spec, plan);
  qp::Nlp& nlp = col.nlp();
  Eigen::VectorXd x = col.pack(Q, col.staticForces(Q));
  Eigen::VectorXd g(nlp.numConstraints()), jv(static_cast<Eigen::Index>(nlp.jacobianRows().size())),
      hv(static_cast<Eigen::Index>(nlp.hessianRows().size())), grad(nlp.numVariables());
  const Eigen::VectorXd lambda = Eigen::VectorXd::Zero(nlp.numConstraints());
  bench::LatencyRecorder rec;
  for (auto _ : state) {
    x[10] += 1e-9;  // a new point: the kinematics are recomputed
    rec.start();
    benchmark::DoNotOptimize(nlp.objective(x));
    nlp.gradient(x, grad);
    nlp.constraints(x, g);
    nlp.jacobianValues(x, jv);
    nlp.gaussNewtonHessian(x, 1.0, lambda, hv);
    rec.stop();
  }
  rec.report(state);
  state.counters["variables"] = nlp.numVariables();
  state.counters["constraints"] = nlp.numConstraints();
  state.counters["jacobian_nonzeros"] = static_cast<double>(jv.size());
}
BENCHMARK(BM_NlpEvaluation)->MinTime(2.0)->Unit(benchmark::kMillisecond);

/// Ipopt and NLopt (SLSQP) on the reduced weight shift: the first 11 knots, legs + torso + base, ~500 variables.
void BM_ReducedSlice(benchmark::State& state) {
  const io::MotionConfig c = io::loadMotionConfig(spec("foot_spread_left"));
  const auto& m = *c.robot.model;
  const offline::MotionPlan plan = offline::makePlan(c.spec, m, c.robot.description);
  const Eigen::MatrixXd Q = offline::initialGuess(c.spec, plan, m, c.robot.description);
  offline::CollocationOptions o;
  o.max_knots = 11;
  o.torque_limits = o.velocity_limits = o.force_rate_limits = false;
  o.extra_frozen_joints = {"l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
                           "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow"};
  model::KinematicsData kin = m.createData();
  kin.update(m, plan.q_start, Eigen::VectorXd::Zero(m.nv()));
  o.end_com = Eigen::Vector2d(kin.com().x(), kin.com().y() - 0.02);
  for (auto _ : state) {
    offline::Collocation a(m, c.robot.description, c.spec, plan, o), b(m, c.robot.description, c.spec, plan, o);
    const Eigen::MatrixXd g = Q.leftCols(a.knots());
    const Eigen::VectorXd x0 = a.pack(g, a.staticForces(g));
    a.nlp().setInitialPoint(x0.cwiseMax(a.nlp().variableLower()).cwiseMin(a.nlp().variableUpper()));
    b.nlp().setInitialPoint(x0.cwiseMax(b.nlp().variableLower()).cwiseMin(b.nlp().variableUpper()));
    qp::IpoptOptions io;
    io.hessian = qp::HessianMode::kGaussNewton;
    io.tol = 1e-10;
    io.constr_viol_tol = 1e-10;
    const qp::NlpResult ri = qp::solveIpopt(a.nlp(), io);
    qp::NloptOptions no;
    no.constraint_tol = 1e-9;
    no.ftol_rel = 1e-10;
    no.xtol_rel = 1e-8;
    no.max_time = 300.0;
    const qp::NlpResult rn = qp::solveNlopt(b.nlp(), no);
    const int nq = a.knots() * a.knotVariables();
    state.counters["variables"] = a.nlp().numVariables();
    state.counters["ipopt_s"] = ri.wall_time;
    state.counters["nlopt_s"] = rn.wall_time;
    state.counters["nlopt_over_ipopt"] = rn.wall_time / ri.wall_time;
    state.counters["objective_rel_diff"] = std::abs(ri.objective - rn.objective) / std::abs(ri.objective);
    state.counters["max_q_diff_rad"] = (ri.x.head(nq) - rn.x.head(nq)).cwiseAbs().maxCoeff();
    state.counters["both_converged"] = ri.converged() && rn.converged() ? 1 : 0;
  }
}
BENCHMARK(BM_ReducedSlice)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

int main(int argc, char** argv) {
  registerAll();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
