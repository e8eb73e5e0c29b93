#include "locoman/trajectory/trajectory.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"

namespace locoman::trajectory {

namespace {

constexpr double kQuaternionTolerance = 1e-6;
constexpr double kTimeTolerance = 1e-9;

std::vector<std::string> splitSpaces(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::vector<std::string> splitCommas(const std::string& s) {
  std::vector<std::string> out;
  size_t b = 0;
  while (true) {
    const size_t e = s.find(',', b);
    out.push_back(s.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return out;
}

bool parseDouble(const std::string& s, double& v) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  const auto [p, ec] = std::from_chars(b, e, v);
  return ec == std::errc() && p == e && std::isfinite(v);
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

void appendPose(std::vector<std::string>& c, const std::string& prefix) {
  for (const char* s : {"x", "y", "z", "qx", "qy", "qz", "qw"}) c.push_back(prefix + s);
}

}  // namespace

const char* toString(ContactGroup group) noexcept {
  switch (group) {
    case ContactGroup::kLeftFoot: return "left_foot";
    case ContactGroup::kRightFoot: return "right_foot";
    case ContactGroup::kSeat: return "seat";
  }
  return "unknown";
}

void Trajectory::resize(int knots) {
  const int P = static_cast<int>(header.contact_points.size());
  t = Eigen::VectorXd::Zero(knots);
  phase.assign(static_cast<size_t>(knots), 0);
  contact.assign(static_cast<size_t>(knots), {false, false, false});
  q = Eigen::MatrixXd::Zero(nq(), knots);
  v = Eigen::MatrixXd::Zero(nv(), knots);
  com = Eigen::MatrixXd::Zero(3, knots);
  com_velocity = Eigen::MatrixXd::Zero(3, knots);
  zmp = Eigen::MatrixXd::Zero(2, knots);
  left_sole = Eigen::MatrixXd::Zero(7, knots);
  right_sole = Eigen::MatrixXd::Zero(7, knots);
  forces = Eigen::MatrixXd::Zero(3 * P, knots);
}

std::string Trajectory::check() const {
  const int K = knots();
  const int P = static_cast<int>(header.contact_points.size());
  auto bad = [](const std::string& what) { return what; };
  if (K < 2) return bad("a trajectory needs at least 2 knots, has " + std::to_string(K));
  if (!(header.knot_interval > 0.0) || !std::isfinite(header.knot_interval)) return bad("knot_interval must be positive");
  if (header.phases.empty()) return bad("no phases");
  if (static_cast<int>(phase.size()) != K || static_cast<int>(contact.size()) != K || q.rows() != nq() ||
      q.cols() != K || v.rows() != nv() || v.cols() != K || com.rows() != 3 || com.cols() != K ||
      com_velocity.cols() != K || zmp.rows() != 2 || zmp.cols() != K || left_sole.rows() != 7 ||
      left_sole.cols() != K || right_sole.rows() != 7 || right_sole.cols() != K || forces.rows() != 3 * P ||
      forces.cols() != K) {
    return bad("column sizes do not match " + std::to_string(K) + " knots, " + std::to_string(header.joints.size()) +
               " joints and " + std::to_string(P) + " contact points");
  }
  std::set<std::string> names;
  for (const auto& c : header.contact_points) {
    if (c.name.empty() || c.name.find_first_of(" ,") != std::string::npos || !names.insert(c.name).second) {
      return bad("contact point name '" + c.name + "' is empty, has a space or comma, or is used twice");
    }
    if (!c.point.allFinite()) return bad("contact point '" + c.name + "' is not finite");
  }
  for (int k = 0; k < K; ++k) {
    const std::string at = " at knot " + std::to_string(k);
    if (!std::isfinite(t[k])) return bad("t is not finite" + at);
    if (std::abs(t[k] - t[0] - k * header.knot_interval) > kTimeTolerance * std::max(1.0, std::abs(t[k]))) {
      return bad("t = " + fmt(t[k]) + at + " is not t0 + k * knot_interval");
    }
    if (phase[static_cast<size_t>(k)] < 0 || phase[static_cast<size_t>(k)] >= static_cast<int>(header.phases.size())) {
      return bad("phase index " + std::to_string(phase[static_cast<size_t>(k)]) + at + " is not one of the " +
                 std::to_string(header.phases.size()) + " phases");
    }
    if (!q.col(k).allFinite() || !v.col(k).allFinite() || !com.col(k).allFinite() ||
        !com_velocity.col(k).allFinite() || !zmp.col(k).allFinite() || !left_sole.col(k).allFinite() ||
        !right_sole.col(k).allFinite() || !forces.col(k).allFinite()) {
      return bad("a value is not finite" + at);
    }
    if (std::abs(q.col(k).segment<4>(3).norm() - 1.0) > kQuaternionTolerance ||
        std::abs(left_sole.col(k).tail<4>().norm() - 1.0) > kQuaternionTolerance ||
        std::abs(right_sole.col(k).tail<4>().norm() - 1.0) > kQuaternionTolerance) {
      return bad("a quaternion is not of unit norm" + at);
    }
  }
  return {};
}

std::vector<std::string> columnNames(const TrajectoryHeader& h) {
  std::vector<std::string> c = {"t", "phase", "phase_name", "left_contact", "right_contact", "seat_contact"};
  for (const char* s : {"base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw"}) c.emplace_back(s);
  for (const auto& j : h.joints) c.push_back("q_" + j);
  for (const char* s : {"v_base_x", "v_base_y", "v_base_z", "v_base_wx", "v_base_wy", "v_base_wz"}) c.emplace_back(s);
  for (const auto& j : h.joints) c.push_back("v_" + j);
  for (const char* s : {"com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz", "zmp_x", "zmp_y"}) c.emplace_back(s);
  appendPose(c, "left_sole_");
  appendPose(c, "right_sole_");
  for (const auto& p : h.contact_points) {
    for (const char* a : {"_x", "_y", "_z"}) c.push_back("f_" + p.name + a);
  }
  return c;
}

void writeTrajectoryCsv(const std::string& path, const Trajectory& tr) {
  if (const std::string problem = tr.check(); !problem.empty()) {
    throw std::invalid_argument("writeTrajectoryCsv(" + path + "): " + problem);
  }
  std::ofstream out(path);
  if (!out) throw Error("cannot write " + path);
  const TrajectoryHeader& h = tr.header;
  auto joinSpaces = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& w : v) s += (s.empty() ? "" : " ") + w;
    return s;
  };
  out << "# locoman_trajectory: " << kSchemaVersion << "\n"
      << "# motion: " << h.motion << "\n"
      << "# robot: " << h.robot << "\n"
      << "# urdf_sha256: " << h.urdf_sha256 << "\n"
      << "# spec_sha256: " << h.spec_sha256 << "\n"
      << "# knot_interval: " << fmt(h.knot_interval) << "\n"
      << "# friction: " << fmt(h.friction) << "\n"
      << "# left_sole_frame: " << h.left_sole_frame << "\n"
      << "# right_sole_frame: " << h.right_sole_frame << "\n"
      << "# joints: " << joinSpaces(h.joints) << "\n"
      << "# phases: " << joinSpaces(h.phases) << "\n"
      << "# contact_points: " << h.contact_points.size() << "\n";
  for (const auto& p : h.contact_points) {
    out << "# contact_point: " << p.name << " " << toString(p.group) << " " << p.frame << " " << fmt(p.point.x())
        << " " << fmt(p.point.y()) << " " << fmt(p.point.z()) << "\n";
  }
  if (h.seat_box) {
    const auto& b = *h.seat_box;
    out << "# seat_box: " << fmt(b.centre.x()) << " " << fmt(b.centre.y()) << " " << fmt(b.centre.z()) << " "
        << fmt(b.size.x()) << " " << fmt(b.size.y()) << " " << fmt(b.size.z()) << "\n";
  } else {
    out << "# seat_box: none\n";
  }
  const std::vector<std::string> cols = columnNames(h);
  for (size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
  out << "\n";
  std::string line;
  for (int k = 0; k < tr.knots(); ++k) {
    line.clear();
    const auto& c = tr.contact[static_cast<size_t>(k)];
    const int ph = tr.phase[static_cast<size_t>(k)];
    line += fmt(tr.t[k]) + "," + std::to_string(ph) + "," + h.phases[static_cast<size_t>(ph)] + "," +
            (c[0] ? "1" : "0") + "," + (c[1] ? "1" : "0") + "," + (c[2] ? "1" : "0");
    auto put = [&](const auto& col) {
      for (Eigen::Index i = 0; i < col.size(); ++i) line += "," + fmt(col[i]);
    };
    put(tr.q.col(k));
    put(tr.v.col(k));
    put(tr.com.col(k));
    put(tr.com_velocity.col(k));
    put(tr.zmp.col(k));
    put(tr.left_sole.col(k));
    put(tr.right_sole.col(k));
    put(tr.forces.col(k));
    out << line << "\n";
  }
  if (!out) throw Error("failed writing " + path);
}

Trajectory readTrajectoryCsv(const std::string& path) {
  checkFileSize(path, kMaxTableBytes, "the trajectory file");
  std::ifstream file(path);
  if (!file) throw ParseError(path, 0, "cannot open the trajectory file");
  return parseTrajectoryCsv(file, path);
}

Trajectory parseTrajectoryCsv(std::istream& in, const std::string& path) {
  Trajectory tr;
  TrajectoryHeader& h = tr.header;
  int line_no = 0;
  std::string line;
  auto next = [&](const std::string& what) {
    if (!std::getline(in, line)) throw ParseError(path, line_no + 1, "unexpected end of file, expected " + what);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
  };
  auto header = [&](const std::string& key) {
    next("the header line '# " + key + ": ...'");
    const std::string prefix = "# " + key + ":";
    if (line.rfind(prefix, 0) != 0) {
      throw ParseError(path, line_no, "expected the header line '# " + key + ": ...', found '" + line + "'");
    }
    std::string value = line.substr(prefix.size());
    while (!value.empty() && value.front() == ' ') value.erase(value.begin());
    return value;
  };
  auto number = [&](const std::string& s, const std::string& what) {
    double v = 0.0;
    if (!parseDouble(s, v)) throw ParseError(path, line_no, what + ": expected a finite number, found '" + s + "'");
    return v;
  };
  const std::string version = header("locoman_trajectory");
  if (version != std::to_string(kSchemaVersion)) {
    throw ParseError(path, line_no, "locoman_trajectory: schema version " + version + ", this build reads " +
                                        std::to_string(kSchemaVersion));
  }
  h.motion = header("motion");
  h.robot = header("robot");
  h.urdf_sha256 = header("urdf_sha256");
  h.spec_sha256 = header("spec_sha256");
  h.knot_interval = number(header("knot_interval"), "knot_interval");
  if (!(h.knot_interval > 0.0)) throw ParseError(path, line_no, "knot_interval must be positive");
  h.friction = number(header("friction"), "friction");
  h.left_sole_frame = header("left_sole_frame");
  h.right_sole_frame = header("right_sole_frame");
  h.joints = splitSpaces(header("joints"));
  h.phases = splitSpaces(header("phases"));
  if (h.phases.empty()) throw ParseError(path, line_no, "phases: no phase names");
  const double np = number(header("contact_points"), "contact_points");
  if (np < 0 || np != std::floor(np) || np > 64) throw ParseError(path, line_no, "contact_points: expected 0..64");
  for (int i = 0; i < static_cast<int>(np); ++i) {
    const std::vector<std::string> w = splitSpaces(header("contact_point"));
    if (w.size() != 6) {
      throw ParseError(path, line_no, "contact_point: expected '<name> <group> <frame> <x> <y> <z>', found " +
                                          std::to_string(w.size()) + " fields");
    }
    ContactPoint p;
    p.name = w[0];
    if (w[1] == "left_foot") {
      p.group = ContactGroup::kLeftFoot;
    } else if (w[1] == "right_foot") {
      p.group = ContactGroup::kRightFoot;
    } else if (w[1] == "seat") {
      p.group = ContactGroup::kSeat;
    } else {
      throw ParseError(path, line_no, "contact_point: group '" + w[1] + "' (expected left_foot, right_foot or seat)");
    }
    p.frame = w[2];
    p.point = Eigen::Vector3d(number(w[3], "contact_point x"), number(w[4], "contact_point y"),
                              number(w[5], "contact_point z"));
    h.contact_points.push_back(p);
  }
  const std::string seat = header("seat_box");
  if (seat != "none") {
    const std::vector<std::string> w = splitSpaces(seat);
    if (w.size() != 6) throw ParseError(path, line_no, "seat_box: expected 'none' or 6 numbers");
    SeatBox b;
    for (int i = 0; i < 3; ++i) {
      b.centre[i] = number(w[static_cast<size_t>(i)], "seat_box centre");
      b.size[i] = number(w[static_cast<size_t>(3 + i)], "seat_box size");
      if (!(b.size[i] > 0.0)) throw ParseError(path, line_no, "seat_box: sizes must be positive");
    }
    h.seat_box = b;
  }
  next("the column header row");
  const std::vector<std::string> expected = columnNames(h);
  const std::vector<std::string> found = splitCommas(line);
  if (found != expected) {
    size_t i = 0;
    while (i < found.size() && i < expected.size() && found[i] == expected[i]) ++i;
    throw ParseError(path, line_no,
                     "column " + std::to_string(i + 1) + ": expected '" +
                         (i < expected.size() ? expected[i] : std::string("(end of row)")) + "', found '" +
                         (i < found.size() ? found[i] : std::string("(end of row)")) + "' (" +
                         std::to_string(expected.size()) + " columns expected for " + std::to_string(h.joints.size()) +
                         " joints and " + std::to_string(h.contact_points.size()) + " contact points)");
  }
  std::vector<std::vector<double>> rows;
  std::vector<int> phases;
  std::vector<std::array<bool, 3>> contacts;
  std::vector<int> row_lines;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> f = splitCommas(line);
    if (f.size() != expected.size()) {
      throw ParseError(path, line_no, "expected " + std::to_string(expected.size()) + " fields, found " +
                                          std::to_string(f.size()));
    }
    std::vector<double> r(f.size(), 0.0);
    for (size_t i = 0; i < f.size(); ++i) {
      if (i == 2) continue;  // phase_name
      if (!parseDouble(f[i], r[i])) {
        throw ParseError(path, line_no, "column '" + expected[i] + "': expected a finite number, found '" + f[i] + "'");
      }
    }
    const int ph = static_cast<int>(r[1]);
    if (r[1] != ph || ph < 0 || ph >= static_cast<int>(h.phases.size())) {
      throw ParseError(path, line_no, "phase " + f[1] + " is not an index into the " + std::to_string(h.phases.size()) +
                                          " phases");
    }
    if (f[2] != h.phases[static_cast<size_t>(ph)]) {
      throw ParseError(path, line_no, "phase_name '" + f[2] + "' does not match phase " + f[1] + " ('" +
                                          h.phases[static_cast<size_t>(ph)] + "')");
    }
    std::array<bool, 3> c{};
    for (int i = 0; i < 3; ++i) {
      const double v = r[static_cast<size_t>(3 + i)];
      if (v != 0.0 && v != 1.0) throw ParseError(path, line_no, "column '" + expected[static_cast<size_t>(3 + i)] + "': expected 0 or 1");
      c[static_cast<size_t>(i)] = v == 1.0;
    }
    rows.push_back(std::move(r));
    phases.push_back(ph);
    contacts.push_back(c);
    row_lines.push_back(line_no);
  }
  const int K = static_cast<int>(rows.size());
  if (K < 2) throw ParseError(path, line_no, "a trajectory needs at least 2 knots, found " + std::to_string(K));
  tr.resize(K);
  const int nq = tr.nq(), nv = tr.nv(), P3 = 3 * static_cast<int>(h.contact_points.size());
  for (int k = 0; k < K; ++k) {
    const auto& r = rows[static_cast<size_t>(k)];
    size_t c = 0;
    tr.t[k] = r[c];
    c = 6;
    for (int i = 0; i < nq; ++i) tr.q(i, k) = r[c++];
    for (int i = 0; i < nv; ++i) tr.v(i, k) = r[c++];
    for (int i = 0; i < 3; ++i) tr.com(i, k) = r[c++];
    for (int i = 0; i < 3; ++i) tr.com_velocity(i, k) = r[c++];
    for (int i = 0; i < 2; ++i) tr.zmp(i, k) = r[c++];
    for (int i = 0; i < 7; ++i) tr.left_sole(i, k) = r[c++];
    for (int i = 0; i < 7; ++i) tr.right_sole(i, k) = r[c++];
    for (int i = 0; i < P3; ++i) tr.forces(i, k) = r[c++];
  }
  tr.phase = phases;
  tr.contact = contacts;
  if (const std::string problem = tr.check(); !problem.empty()) {
    // Point at the knot's line when the message names one.
    int where = line_no;
    const auto pos = problem.find("at knot ");
    if (pos != std::string::npos) {
      const int k = std::atoi(problem.c_str() + pos + 8);
      if (k >= 0 && k < K) where = row_lines[static_cast<size_t>(k)];
    }
    throw ParseError(path, where, problem);
  }
  return tr;
}

}  // namespace locoman::trajectory
