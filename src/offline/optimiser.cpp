#include "locoman/offline/optimiser.hpp"

#include <dart/config.hpp>
#include <openssl/evp.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/offline/plan.hpp"
#include "locoman/trajectory/spline.hpp"

namespace locoman::offline {

namespace {

double seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

std::string num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string sha256File(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path + " to hash it");
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  if (ctx == nullptr || EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr) != 1) {
    EVP_MD_CTX_free(ctx);
    throw Error("OpenSSL: SHA-256 unavailable");
  }
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    if (in.gcount() > 0) EVP_DigestUpdate(ctx, buf, static_cast<size_t>(in.gcount()));
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx, md, &len);
  EVP_MD_CTX_free(ctx);
  std::ostringstream o;
  for (unsigned int i = 0; i < len; ++i) o << std::hex << std::setw(2) << std::setfill('0') << static_cast<int>(md[i]);
  return o.str();
}

std::map<std::string, std::string> libraryVersions() {
  return {{"ipopt", qp::ipoptVersion()},
          {"nlopt", qp::nloptVersion()},
          {"dart", DART_VERSION},
          {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                        std::to_string(EIGEN_MINOR_VERSION)}};
}

trajectory::Trajectory makeTrajectory(const MotionSpec& spec, const MotionPlan& plan,
                                      const std::vector<PointDefinition>& points, const Eigen::MatrixXd& q,
                                      const Eigen::MatrixXd& forces, const model::RobotModel& model,
                                      const model::RobotDescription& d, const Provenance& prov) {
  trajectory::Trajectory tr;
  auto& h = tr.header;
  h.motion = spec.name;
  h.robot = d.name;
  h.urdf_sha256 = prov.urdf_sha256;
  h.spec_sha256 = prov.spec_sha256;
  h.knot_interval = plan.h;
  h.friction = spec.friction;
  h.left_sole_frame = d.frames.left_sole;
  h.right_sole_frame = d.frames.right_sole;
  h.joints = model.jointNames();
  h.phases = plan.phase_names;
  for (const auto& p : points) h.contact_points.push_back({p.name, p.group, p.frame, p.point});
  if (plan.seat) h.seat_box = plan.seat->box;
  const int K = static_cast<int>(q.cols());
  tr.resize(K);
  tr.q = q;
  trajectory::ConfigurationSpline cs;
  cs.fit(0.0, plan.h, q);
  Eigen::VectorXd qk(model.nq()), vk(model.nv());
  model::KinematicsData kin = model.createData();
  const model::FrameId sole[2] = {model.frameId(d.frames.left_sole), model.frameId(d.frames.right_sole)};
  for (int k = 0; k < K; ++k) {
    tr.t[k] = k * plan.h;
    tr.phase[static_cast<size_t>(k)] = plan.phase_of_knot[static_cast<size_t>(k)];
    tr.contact[static_cast<size_t>(k)] = plan.contact[static_cast<size_t>(k)];
    cs.evaluate(k * plan.h, qk, vk);
    tr.v.col(k) = vk;
    kin.update(model, q.col(k), vk);
    tr.com.col(k) = kin.com();
    for (int side = 0; side < 2; ++side) {
      const Eigen::Isometry3d T = kin.framePose(model, sole[side]);
      Eigen::MatrixXd& S = side == 0 ? tr.left_sole : tr.right_sole;
      S.col(k).head<3>() = T.translation();
      S.col(k).tail<4>() = Eigen::Quaterniond(T.linear()).coeffs();
    }
    // ZMP: centre of pressure of the foot forces on the ground (their points lie on the plane z = 0).
    double fz = 0.0;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < points.size(); ++i) {
      if (points[i].group == trajectory::ContactGroup::kSeat) continue;
      const Eigen::Vector3d f = forces.col(k).segment<3>(3 * static_cast<Eigen::Index>(i));
      const Eigen::Vector3d p = kin.framePose(model, model.frameId(points[i].frame)) * points[i].point;
      fz += f.z();
      m += f.z() * p.head<2>();
    }
    tr.zmp.col(k) = fz > 1e-6 ? Eigen::Vector2d(m / fz) : Eigen::Vector2d(kin.com().head<2>());
  }
  trajectory::CubicSpline com;
  com.fit(0.0, plan.h, tr.com);
  Eigen::VectorXd c(3), cv(3);
  for (int k = 0; k < K; ++k) {
    com.evaluate(k * plan.h, c, &cv);
    tr.com_velocity.col(k) = cv;
  }
  tr.forces = forces;
  return tr;
}

OptimisationResult optimise(const MotionSpec& spec, const model::RobotModel& model, const model::RobotDescription& d,
                            const Provenance& prov, const qp::NlpProgressCallback& progress,
                            const CollocationOptions& options) {
  OptimisationResult r;
  auto t0 = std::chrono::steady_clock::now();
  r.plan = makePlan(spec, model, d);
  r.plan_time = seconds(t0);
  t0 = std::chrono::steady_clock::now();
  r.guess_q = initialGuess(spec, r.plan, model, d);
  r.guess_time = seconds(t0);
  t0 = std::chrono::steady_clock::now();
  Collocation col(model, d, spec, r.plan, options);
  qp::Nlp& nlp = col.nlp();
  const Eigen::MatrixXd guess = r.guess_q.leftCols(col.knots());
  const Eigen::VectorXd x0 = col.pack(guess, col.staticForces(guess));
  nlp.setInitialPoint(x0.cwiseMax(nlp.variableLower()).cwiseMin(nlp.variableUpper()));
  r.build_time = seconds(t0);
  r.variables = nlp.numVariables();
  r.constraints = nlp.numConstraints();
  r.jacobian_nonzeros = static_cast<int>(nlp.jacobianRows().size());
  r.hessian_nonzeros = static_cast<int>(nlp.hessianRows().size());
  r.guess_max_violation = nlp.maxViolation(nlp.initialPoint(), &r.guess_worst_row);
  r.solver_options = spec.solver.effective();
  r.solve = qp::solveIpopt(nlp, spec.solver, progress);
  r.cost_breakdown = nlp.costBreakdown(r.solve.x);
  Eigen::MatrixXd q, f;
  col.unpack(r.solve.x, q, f);
  r.trajectory = makeTrajectory(spec, r.plan, col.points(), q, f, model, d, prov);
  return r;
}

std::string metaYaml(const MotionSpec& spec, const OptimisationResult& r, const Provenance& p) {
  std::ostringstream o;
  o << "# Provenance of trajectory.csv, written by `locoman optimise`. Do not edit: regenerate it with the command\n"
    << "# below (scripts/regenerate_trajectories.sh regenerates every committed trajectory).\n"
    << "schema_version: 1\n"
    << "motion: " << spec.name << "\n"
    << "kind: " << toString(spec.kind) << "\n"
    << "command: " << quoted(p.command) << "\n"
    << "commit: " << p.commit << "\n";
  {
    const std::time_t now = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    o << "generated_utc: " << buf << "\n";
  }
  o << "spec: {file: " << quoted(p.spec_file) << ", sha256: " << p.spec_sha256 << "}\n"
    << "robot: {file: " << quoted(p.robot_file) << ", sha256: " << p.robot_sha256 << "}\n"
    << "urdf: {file: " << quoted(p.urdf_file) << ", sha256: " << p.urdf_sha256 << "}\n"
    << "home_posture: {file: " << quoted(p.home_file) << ", sha256: " << p.home_sha256 << "}\n"
    << "solver:\n"
    << "  name: ipopt\n"
    << "  version: " << qp::ipoptVersion() << "\n"
    << "  options:\n";
  for (const auto& [k, v] : r.solver_options) o << "    " << k << ": " << quoted(v) << "\n";
  o << "status: " << qp::toString(r.solve.status) << "\n"
    << "converged: " << (r.solve.converged() ? "true" : "false") << "\n"
    << "solver_status: " << r.solve.solver_status << "\n"
    << "explanation: " << quoted(r.solve.explanation) << "\n"
    << "iterations: " << r.solve.iterations << "\n"
    << "objective: " << num(r.solve.objective) << "\n"
    << "max_violation: " << num(r.solve.max_violation) << "\n"
    << "worst_row: " << quoted(r.solve.worst_row) << "\n"
    << "wall_time_s: " << num(r.solve.wall_time) << "\n"
    << "setup_time_s: {plan: " << num(r.plan_time) << ", initial_guess: " << num(r.guess_time)
    << ", build: " << num(r.build_time) << "}\n"
    << "initial_guess_max_violation: " << num(r.guess_max_violation) << "\n"
    << "problem: {knots: " << r.plan.knots << ", knot_interval: " << num(r.plan.h) << ", variables: " << r.variables
    << ", constraints: " << r.constraints << ", jacobian_nonzeros: " << r.jacobian_nonzeros
    << ", gauss_newton_hessian_nonzeros: " << r.hessian_nonzeros << "}\n"
    << "cost_terms:\n";
  for (const auto& [k, v] : r.cost_breakdown) o << "  " << k << ": " << num(v) << "\n";
  o << "libraries:\n";
  for (const auto& [k, v] : libraryVersions()) o << "  " << k << ": " << quoted(v) << "\n";
  if (spec.seat) {
    const auto& b = spec.seat->box;
    o << "seat_box: {centre: [" << num(b.centre.x()) << ", " << num(b.centre.y()) << ", " << num(b.centre.z())
      << "], size: [" << num(b.size.x()) << ", " << num(b.size.y()) << ", " << num(b.size.z()) << "], top: "
      << num(b.top()) << "}\n";
  } else {
    o << "seat_box: none\n";
  }
  return o.str();
}

}  // namespace locoman::offline
