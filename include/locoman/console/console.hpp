#pragma once
/// \file
/// \brief The operator's web console: an HTTP + WebSocket server (Boost.Beast, on its own thread with one
/// io_context; Beast stays inside src/console/server.cpp) that serves the page (web/console/) and streams the
/// control loop's state as JSON on /ws, and takes the page's button events back to the runtime through the same
/// control::OperatorInput path as a gamepad's. docs/console.md has the message formats and the design.
///
/// The control loop side (Publisher) is allocation-free and never waits: it writes a Snapshot in place into a
/// SnapshotSlot and drains an EventInbox. The server thread takes the newest snapshot, encodes it once and queues it
/// to every client; each client's queue is bounded and drops its oldest frame, so a slow or stalled client delays
/// neither the others nor the loop.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/console/snapshot.hpp"
#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"

namespace locoman::control {
class Runtime;
}
namespace locoman::gait {
class GaitGenerator;
}
namespace locoman::sim {
struct WalkSample;
struct SceneBox;
class Simulator;
class ClosedLoop;
}  // namespace locoman::sim

namespace locoman::console {

/// \brief A visual shape of a URDF link, in that link's frame.
struct LinkShape {
  std::string link;
  enum class Kind { kBox, kCylinder, kSphere, kMesh } kind = Kind::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< box: x y z; cylinder: radius, length, -; sphere: radius
  std::string mesh;                                ///< kMesh: the URDF's filename (drawn as its link's box if absent)
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero(), rpy = Eigen::Vector3d::Zero();  ///< link_T_visual
  Eigen::Vector4d rgba{0.7, 0.7, 0.7, 1.0};
};

/// \brief The visual shapes of a URDF (box, cylinder, sphere, mesh). Throws ModelError for a file that cannot be read.
[[nodiscard]] std::vector<LinkShape> readVisualShapes(const std::string& urdf_path);

/// \brief What the page is told once, when it connects: the robot's shapes, the scene's boxes, the command.
struct SceneOptions {
  std::string command;                  ///< e.g. "run problems/icub/pick_box.yaml"
  model::RobotFrames frames;            ///< soles and head (the head camera's frame)
  model::SoleGeometry sole;
  std::vector<sim::SceneBox> const* objects = nullptr;  ///< the simulation's boxes (nullptr: none)
  std::vector<std::string> primitives;  ///< the runtime's primitives (buttons); empty without a runtime
  bool accepts_events = false;          ///< the command has a multi-mode runtime that takes button events
  std::string events_refused_reason;    ///< why not, when it has none
};

struct SceneInfo {
  std::vector<model::FrameId> link_frames;  ///< the links whose poses each snapshot carries (Snapshot::links)
  model::FrameId left_sole = -1, right_sole = -1, head = -1;
  model::SoleGeometry sole;
  std::vector<std::string> primitives;
  bool accepts_events = false;
  std::string events_refused_reason;
  std::string json;  ///< the "scene" message
};

/// \brief Reads the URDF's shapes and builds the scene message. Throws ModelError / UnknownNameError.
[[nodiscard]] SceneInfo buildScene(const model::RobotModel& model, const SceneOptions& options);

/// \brief The control loop's side: fills the slot's back snapshot from the loop's state and publishes it. Every
/// member is allocation-free and noexcept (the forward kinematics run on preallocated data).
class Publisher {
 public:
  Publisher(const model::RobotModel& model, const SceneInfo& scene, SnapshotSlot& slot);
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// \brief The snapshot being filled (the slot's back buffer; its old contents are overwritten field by field).
  [[nodiscard]] Snapshot& snapshot() noexcept { return slot_.back(); }
  /// \brief Base pose, joints, the links' poses (forward kinematics of q) and the support polygon of the feet in
  /// contact (call after setSample, which sets the contacts).
  void setConfiguration(const Eigen::Ref<const Eigen::VectorXd>& q) noexcept;
  /// \brief Time, CoM, ZMP, contacts, CoP margin, controller time, fall.
  void setSample(const sim::WalkSample& s) noexcept;
  /// \brief The gait's placed footsteps (the newest kMaxFootsteps) and its planned ones (GaitGenerator::plannedFootsteps).
  void setFootsteps(const gait::GaitGenerator* gait) noexcept;
  /// \brief Mode, blend, switches and the newest refusals, from the runtime's switch log.
  void setRuntime(const control::Runtime& runtime) noexcept;
  /// \brief The operator's input of this tick (velocity command and events).
  void setInput(const control::OperatorInput& input) noexcept;
  /// \brief The scene's boxes (world_T_box, SceneOptions::objects order). The caller reads them from the simulator
  /// (sim::Simulator::objectPose, which allocates in DART: the physics half of the tick).
  void setObjects(const Eigen::Isometry3d* world_T_box, int n) noexcept;
  /// \brief Stamps the tick and its wall time and hands the snapshot over.
  void publish() noexcept;
  /// \brief One closed-loop tick, as `locoman run` publishes it: the loop's simulated state and sample, the gait's
  /// footsteps, the runtime, the operator's input, the boxes (read by the caller: see setObjects), then publish().
  void publishClosedLoop(const sim::ClosedLoop& loop, const control::OperatorInput& input,
                         const Eigen::Isometry3d* world_T_box, int n) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  SnapshotSlot& slot_;
};

/// \brief Appends the "state" message of a snapshot (JSON) to `out`; `seq` is the server's frame number, `repeat`
/// says that the snapshot is the one of the previous frame (the loop published none since).
void encodeSnapshot(const Snapshot& s, std::uint64_t seq, bool repeat, std::string& out);

/// \brief What a message from the page was.
enum class MessageKind { kEvent, kBadJson, kUnknownEvent, kNotAccepted };
/// \brief Parses `{"type":"event","event":"mode:walking"}` (the events of input::parseEventSpec: mode:..., primitive:
/// <name>, grip:close|open, stop) against the runtime's primitives. On anything else returns the kind and sets
/// `error` (what was expected, what came).
[[nodiscard]] MessageKind parseClientMessage(std::string_view text, const SceneInfo& scene, control::Event& out,
                                             std::string& error);

struct ServerSettings {
  std::string address = "127.0.0.1";  ///< loopback by default
  std::uint16_t port = 8080;          ///< 0: any free port (see Server::port())
  std::string web_root;               ///< folder of index.html (empty: defaultWebRoot())
  std::size_t client_queue = 4;       ///< frames queued per client; when full the oldest waiting one is dropped
  /// s between two frames: the stream runs at this fixed rate (100 Hz) whatever the loop's speed; each frame carries
  /// the newest snapshot, marked `"repeat":true` when no tick was published since the previous frame.
  double frame_interval = 0.01;
  int socket_send_buffer = 0;         ///< bytes, SO_SNDBUF of client sockets (0: the system's); tests make it small
  /// Nice value of the server thread (Linux, best effort): on a busy host the control loop wins the cores.
  int thread_nice = 5;
};

/// \brief `LOCOMAN_CONSOLE_WEB` if set, else the source tree's web/console.
[[nodiscard]] std::string defaultWebRoot();

/// \brief "A.B.C.D:PORT", "A.B.C.D" (port 8080) or ":PORT". Throws ConfigError naming the flag.
[[nodiscard]] ServerSettings parseConsoleEndpoint(const std::string& text);

struct ServerStatistics {
  std::uint64_t frames = 0;           ///< frames encoded and queued (seq of the last one)
  std::uint64_t repeated = 0;         ///< of which repeated the previous snapshot (no new tick)
  std::uint64_t frames_sent = 0;      ///< frames written to clients, over all clients
  std::uint64_t frames_dropped = 0;   ///< stale frames dropped from full client queues
  std::uint64_t clients_connected = 0, clients_total = 0;
  std::uint64_t messages = 0, events_accepted = 0, bad_json = 0, unknown_events = 0, events_not_accepted = 0,
                inbox_full = 0;
  std::uint64_t http_requests = 0, http_not_found = 0;
  std::size_t max_queue = 0;          ///< the longest any client's queue was
};

/// \brief The server. Binds in the constructor (throws locoman::Error naming the address if it cannot) and serves
/// on its own thread until destroyed.
class Server {
 public:
  Server(const ServerSettings& settings, const SceneInfo& scene, SnapshotSlot& slot, EventInbox& inbox);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;
  [[nodiscard]] std::uint16_t port() const noexcept;
  [[nodiscard]] ServerStatistics statistics() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// \brief Everything a command needs: the slot, the inbox, the publisher and the server.
class Console {
 public:
  Console(const model::RobotModel& model, const SceneOptions& scene, const ServerSettings& server);
  ~Console();
  [[nodiscard]] Publisher& publisher() noexcept { return *publisher_; }
  [[nodiscard]] EventInbox& inbox() noexcept { return inbox_; }
  [[nodiscard]] Server& server() noexcept { return *server_; }
  [[nodiscard]] const Server& server() const noexcept { return *server_; }
  [[nodiscard]] const SceneInfo& scene() const noexcept { return scene_; }

 private:
  SceneInfo scene_;
  std::unique_ptr<SnapshotSlot> slot_;
  EventInbox inbox_;
  std::unique_ptr<Publisher> publisher_;
  std::unique_ptr<Server> server_;
};

}  // namespace locoman::console
