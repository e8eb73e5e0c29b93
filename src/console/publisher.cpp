// The control loop's side of the console: fills the snapshot in place (forward kinematics on preallocated data) and
// publishes it through the triple buffer. Allocation-free and noexcept after construction
// (tests/rt/console_alloc_test.cpp).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "locoman/console/console.hpp"
#include "locoman/control/runtime.hpp"
#include "locoman/gait/gait_generator.hpp"
#include "locoman/sim/loop.hpp"
#include "locoman/sim/simulator.hpp"
#include "locoman/sim/walking.hpp"

namespace locoman::console {

namespace {

void toPose(const Eigen::Isometry3d& T, Pose& out) noexcept {
  const Eigen::Quaterniond q(T.linear());
  for (int i = 0; i < 3; ++i) out.p[i] = T.translation()[i];
  out.q[0] = q.x();
  out.q[1] = q.y();
  out.q[2] = q.z();
  out.q[3] = q.w();
}

struct Pt {
  double x, y;
};

double cross(const Pt& o, const Pt& a, const Pt& b) noexcept {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// Andrew's monotone chain on at most kMaxPolygon points, counter-clockwise, into out (at most kMaxPolygon vertices).
int convexHull(Pt* pts, int n, double (*out)[2]) noexcept {
  for (int i = 1; i < n; ++i) {  // insertion sort by x, then y (n <= 8)
    const Pt p = pts[i];
    int j = i - 1;
    while (j >= 0 && (pts[j].x > p.x || (pts[j].x == p.x && pts[j].y > p.y))) {
      pts[j + 1] = pts[j];
      --j;
    }
    pts[j + 1] = p;
  }
  Pt hull[2 * kMaxPolygon];
  int k = 0;
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0.0) --k;
    hull[k++] = pts[i];
  }
  for (int i = n - 2, lower = k + 1; i >= 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0.0) --k;
    hull[k++] = pts[i];
  }
  const int m = std::min(std::max(k - 1, 0), kMaxPolygon);
  for (int i = 0; i < m; ++i) {
    out[i][0] = hull[i].x;
    out[i][1] = hull[i].y;
  }
  return m;
}

}  // namespace

struct Publisher::Impl {
  const model::RobotModel& model;
  SceneInfo scene;
  model::KinematicsData data;
  Eigen::VectorXd v;
  Eigen::VectorXd q_loop, v_loop;  // publishClosedLoop's copy of the loop's state
  std::chrono::steady_clock::time_point first{}, last{};
  double t_first = 0.0;
  std::uint64_t ticks = 0;
  Impl(const model::RobotModel& m, const SceneInfo& s)
      : model(m),
        scene(s),
        data(m.createData()),
        v(Eigen::VectorXd::Zero(m.nv())),
        q_loop(Eigen::VectorXd::Zero(m.nq())),
        v_loop(Eigen::VectorXd::Zero(m.nv())) {}
};

Publisher::Publisher(const model::RobotModel& model, const SceneInfo& scene, SnapshotSlot& slot)
    : impl_(std::make_unique<Impl>(model, scene)), slot_(slot) {}
Publisher::~Publisher() = default;

void Publisher::setConfiguration(const Eigen::Ref<const Eigen::VectorXd>& q) noexcept {
  Impl& d = *impl_;
  Snapshot& s = slot_.back();
  d.data.update(d.model, q, d.v);
  for (int i = 0; i < 3; ++i) s.base.p[i] = q[i];
  for (int i = 0; i < 4; ++i) s.base.q[i] = q[3 + i];
  s.nj = std::min(d.model.nj(), kMaxJoints);
  for (int j = 0; j < s.nj; ++j) s.joints[static_cast<std::size_t>(j)] = q[7 + j];
  s.links_n = static_cast<int>(d.scene.link_frames.size());
  for (int k = 0; k < s.links_n; ++k) {
    toPose(d.data.framePose(d.model, d.scene.link_frames[static_cast<std::size_t>(k)]),
           s.links[static_cast<std::size_t>(k)]);
  }
  // The support polygon: the hull of the soles' footprints of the feet in contact.
  Pt pts[kMaxPolygon];
  int n = 0;
  for (int side = 0; side < 2; ++side) {
    if (!s.contact[side]) continue;
    const Eigen::Isometry3d T = d.data.framePose(d.model, side == 0 ? d.scene.left_sole : d.scene.right_sole);
    const Eigen::Vector2d c = d.scene.sole.centreFor(side == 0);
    const double hx = 0.5 * d.scene.sole.length, hy = 0.5 * d.scene.sole.width;
    for (const double sx : {-1.0, 1.0}) {
      for (const double sy : {-1.0, 1.0}) {
        const Eigen::Vector3d p = T * Eigen::Vector3d(c.x() + sx * hx, c.y() + sy * hy, 0.0);
        pts[n++] = {p.x(), p.y()};
      }
    }
  }
  s.polygon_n = n > 0 ? convexHull(pts, n, s.polygon) : 0;
}

void Publisher::setSample(const sim::WalkSample& w) noexcept {
  Snapshot& s = slot_.back();
  s.t = w.t;
  for (int i = 0; i < 3; ++i) {
    s.com[i] = w.com[i];
    s.com_ref[i] = w.com_ref[i];
  }
  for (int i = 0; i < 2; ++i) {
    s.zmp[i] = w.zmp[i];
    s.zmp_ref[i] = w.zmp_ref[i];
    s.contact[i] = w.contact[i];
  }
  s.cop_margin = w.cop_margin;
  s.fallen = w.fallen;
  s.controller_time = w.controller_time;
}

void Publisher::setFootsteps(const gait::GaitGenerator* gait) noexcept {
  Snapshot& s = slot_.back();
  s.steps_n = 0;
  s.planned_n = 0;
  if (gait == nullptr) return;
  gait::PlannedFootstep plan[kMaxPlanned];
  const int n = gait->plannedFootsteps(plan, kMaxPlanned);
  const int next_index = static_cast<int>(gait->footsteps().size());
  const double dsf = gait->settings().double_support_fraction;
  for (int j = 0; j < n; ++j) {
    Footstep& o = s.planned[static_cast<std::size_t>(s.planned_n++)];
    o.index = next_index + j;
    o.left = plan[j].side == gait::Side::kLeft;
    o.x = plan[j].position.x();
    o.y = plan[j].position.y();
    o.theta = plan[j].theta;
    o.t_start = plan[j].t_step - dsf * plan[j].duration;  // s: its landing (the double support follows)
    o.t_end = -1.0;
  }
  const auto& f = gait->footsteps();
  const std::size_t first = f.size() > static_cast<std::size_t>(kMaxFootsteps) ? f.size() - kMaxFootsteps : 0;
  for (std::size_t i = first; i < f.size(); ++i) {
    Footstep& o = s.steps[static_cast<std::size_t>(s.steps_n++)];
    o.index = f[i].index;
    o.left = f[i].side == gait::Side::kLeft;
    o.x = f[i].position.x();
    o.y = f[i].position.y();
    o.theta = f[i].theta;
    o.t_start = f[i].t_start;
    o.t_end = f[i].t_end;
  }
}

void Publisher::setRuntime(const control::Runtime& rt) noexcept {
  Snapshot& s = slot_.back();
  const control::RuntimeOutput& out = rt.output();
  s.has_runtime = true;
  s.mode = out.mode;
  s.switching = out.switching;
  s.blend = out.blend;
  s.switches_total = rt.switchCount();
  s.refused_total = rt.refusedCount();
  // The newest refusals, oldest first.
  const int kept = std::min(rt.switchCount(), control::Runtime::switchLogCapacity());
  int found = 0;
  RefusedSwitch tmp[kMaxRefusals];
  for (int k = kept - 1; k >= 0 && found < kMaxRefusals; --k) {
    const control::SwitchRecord& r = rt.switchRecord(k);
    if (r.accepted) continue;
    tmp[found++] = {r.t, r.from, r.to, control::toString(r.refusal)};
  }
  s.refusals_n = found;
  for (int i = 0; i < found; ++i) s.refusals[static_cast<std::size_t>(i)] = tmp[found - 1 - i];
}

void Publisher::setInput(const control::OperatorInput& in) noexcept {
  Snapshot& s = slot_.back();
  for (int i = 0; i < 3; ++i) s.command[i] = in.velocity[i];
  s.device_ok = in.device_ok;
  s.events_n = in.num_events;
  for (int i = 0; i < in.num_events; ++i) s.events[static_cast<std::size_t>(i)] = in.events[static_cast<std::size_t>(i)];
}

void Publisher::setObjects(const Eigen::Isometry3d* world_T_box, int n) noexcept {
  Snapshot& s = slot_.back();
  s.objects_n = std::min(n, kMaxObjects);
  for (int i = 0; i < s.objects_n; ++i) toPose(world_T_box[i], s.objects[static_cast<std::size_t>(i)]);
}

void Publisher::publishClosedLoop(const sim::ClosedLoop& loop, const control::OperatorInput& input,
                                  const Eigen::Isometry3d* world_T_box, int n) noexcept {
  Impl& d = *impl_;
  loop.state(d.q_loop, d.v_loop);
  setSample(loop.sample().walk);
  setConfiguration(d.q_loop);
  setFootsteps(loop.runtime().gait());
  setRuntime(loop.runtime());
  setInput(input);
  setObjects(world_T_box, n);
  publish();
}

void Publisher::publish() noexcept {
  Impl& d = *impl_;
  Snapshot& s = slot_.back();
  const auto now = std::chrono::steady_clock::now();
  if (d.ticks == 0) {
    d.first = now;
    d.last = now;
    d.t_first = s.t;
  }
  s.tick = ++d.ticks;
  s.tick_wall = std::chrono::duration<double>(now - d.last).count();
  const double wall = std::chrono::duration<double>(now - d.first).count();
  s.real_time_factor = wall > 0.0 ? (s.t - d.t_first) / wall : 0.0;
  d.last = now;
  slot_.publish();
}

}  // namespace locoman::console
