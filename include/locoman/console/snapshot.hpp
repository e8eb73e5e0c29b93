#pragma once
/// \file
/// \brief What the control loop hands to the web console each tick, and how, without blocking or allocating on its
/// side: a fixed-size Snapshot written in place into a triple buffer (SnapshotSlot, one producer: the control loop,
/// one consumer: the console's server thread), and the operator's button events coming back the other way through a
/// fixed single-producer single-consumer ring (EventInbox) that the loop drains into its control::OperatorInput,
/// exactly where a gamepad's events go.

#include <array>
#include <atomic>
#include <cstdint>

#include "locoman/control/operator_input.hpp"

namespace locoman::console {

inline constexpr int kMaxJoints = 64;
inline constexpr int kMaxLinks = 96;      ///< links with visual shapes (iCub: 39)
inline constexpr int kMaxFootsteps = 48;  ///< the newest footsteps of the gait's history
inline constexpr int kMaxPlanned = 16;    ///< the gait's planned footsteps (iCub over T_p = 1.6 s: 2-3)
inline constexpr int kMaxPolygon = 8;     ///< support polygon vertices (two rectangles' hull)
inline constexpr int kMaxRefusals = 8;    ///< the newest refused switches
inline constexpr int kMaxObjects = 4;

/// \brief A world pose: position (m) and quaternion (x y z w).
struct Pose {
  double p[3] = {0.0, 0.0, 0.0};
  double q[4] = {0.0, 0.0, 0.0, 1.0};
};

struct Footstep {
  int index = 0;
  bool left = true;
  double x = 0.0, y = 0.0, theta = 0.0;  ///< m, m, rad: the sole frame on the ground
  double t_start = 0.0, t_end = -1.0;    ///< s; t_end < 0: still in contact
};

struct RefusedSwitch {
  double t = 0.0;
  control::Mode from = control::Mode::kStanding, to = control::Mode::kStanding;
  const char* reason = "";  ///< control::toString(Refusal): a static string
};

/// \brief One control tick's state, plain data of fixed size (about 10 kB).
struct Snapshot {
  std::uint64_t tick = 0;  ///< control ticks published so far
  double t = 0.0;          ///< s, simulated
  bool has_runtime = false;  ///< the multi-mode runtime runs (`locoman run`): mode and switches are meaningful
  control::Mode mode = control::Mode::kStanding;
  bool switching = false;
  double blend = 1.0;
  bool fallen = false;
  Pose base;                       ///< world_T_base
  int nj = 0;
  std::array<double, kMaxJoints> joints{};  ///< rad, configuration order
  double com[3] = {0, 0, 0}, com_ref[3] = {0, 0, 0};  ///< m, world
  double zmp[2] = {0, 0}, zmp_ref[2] = {0, 0};          ///< m, world ground plane
  bool contact[2] = {false, false};  ///< measured left, right
  double cop_margin = 0.0;           ///< m, positive inside the support polygon
  int polygon_n = 0;                 ///< support polygon of the feet in contact (counter-clockwise, world x y)
  double polygon[kMaxPolygon][2] = {};
  int steps_n = 0;
  std::array<Footstep, kMaxFootsteps> steps{};  ///< placed footsteps, oldest first (the newest kMaxFootsteps)
  int planned_n = 0;
  std::array<Footstep, kMaxPlanned> planned{};  ///< planned footsteps after the one in progress (t_start: landing)
  // The operator's input this tick: the velocity command (vx, vy, omega: the joystick's axes as the runtime reads
  // them) and the button events.
  double command[3] = {0, 0, 0};
  bool device_ok = true;
  int events_n = 0;
  std::array<control::Event, control::OperatorInput::kMaxEvents> events{};
  int switches_total = 0, refused_total = 0;
  int refusals_n = 0;
  std::array<RefusedSwitch, kMaxRefusals> refusals{};  ///< the newest, oldest first
  // Timing.
  double controller_time = 0.0;  ///< s, the controller's part of the tick
  double tick_wall = 0.0;        ///< s of wall clock since the previous publish
  double real_time_factor = 0.0; ///< simulated / wall time since the first publish
  int links_n = 0;
  std::array<Pose, kMaxLinks> links{};  ///< world_T_link of the scene's links (SceneInfo::link_frames order)
  int objects_n = 0;
  std::array<Pose, kMaxObjects> objects{};  ///< world_T_box of the scene's boxes
};

/// \brief A triple buffer: the producer fills back() in place and publish()es it; the consumer take()s the newest
/// published snapshot. Neither side ever waits for the other or allocates; the producer overwrites a snapshot the
/// consumer has not taken (only the newest matters).
class SnapshotSlot {
 public:
  [[nodiscard]] Snapshot& back() noexcept { return buffers_[back_]; }
  void publish() noexcept {
    back_ = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) & kIndex;
    published_.fetch_add(1, std::memory_order_relaxed);
  }
  /// \brief The newest snapshot if one was published since the last take(), else nullptr. Valid until the next take().
  [[nodiscard]] const Snapshot* take() noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return nullptr;
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndex;
    return &buffers_[front_];
  }
  [[nodiscard]] std::uint64_t published() const noexcept { return published_.load(std::memory_order_relaxed); }

 private:
  static constexpr unsigned kIndex = 3u, kFresh = 4u;
  std::array<Snapshot, 3> buffers_{};
  alignas(64) unsigned back_ = 0;
  alignas(64) std::atomic<unsigned> middle_{1};
  alignas(64) unsigned front_ = 2;
  alignas(64) std::atomic<std::uint64_t> published_{0};
};

/// \brief Events from the console (server thread) to the control loop: a bounded single-producer single-consumer
/// ring. A full ring refuses the event (the server counts it and tells the page).
class EventInbox {
 public:
  static constexpr unsigned kCapacity = 64;
  /// \brief Server thread. False when full.
  bool push(const control::Event& e) noexcept {
    const unsigned head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= kCapacity) return false;
    ring_[head % kCapacity] = e;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// \brief Control loop: moves the waiting events into `input` as far as it has room (the rest wait for the next
  /// tick). Returns how many were moved.
  int drainInto(control::OperatorInput& input) noexcept {
    int moved = 0;
    unsigned tail = tail_.load(std::memory_order_relaxed);
    const unsigned head = head_.load(std::memory_order_acquire);
    while (tail != head && input.num_events < control::OperatorInput::kMaxEvents) {
      input.push(ring_[tail % kCapacity]);
      ++tail;
      ++moved;
    }
    tail_.store(tail, std::memory_order_release);
    return moved;
  }

 private:
  std::array<control::Event, kCapacity> ring_{};
  alignas(64) std::atomic<unsigned> head_{0};
  alignas(64) std::atomic<unsigned> tail_{0};
};

}  // namespace locoman::console
