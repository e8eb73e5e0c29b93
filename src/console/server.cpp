// The console's HTTP + WebSocket server: Boost.Beast 1.74 on one io_context and its own thread. This is the only
// translation unit that includes Beast (about 25 s and 1 GB to compile): keep it so.
#include <utility>  // first: Boost 1.74's asio/awaitable.hpp uses std::exchange without including it

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <atomic>
#include <chrono>
#include <deque>
#include <memory>
#include <set>
#include <string>
#include <thread>

#include "locoman/console/console.hpp"
#include "locoman/core/error.hpp"

namespace locoman::console {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

const char* mimeType(const std::string& path) {
  auto ends = [&](const char* ext) {
    const std::string e(ext);
    return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js") || ends(".mjs")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".json")) return "application/json";
  if (ends(".png")) return "image/png";
  if (ends(".md") || ends("LICENSE")) return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

// A request target is served only if it is a plain relative path of [A-Za-z0-9._-/] without "..".
bool safeTarget(std::string_view t) {
  if (t.empty() || t[0] != '/') return false;
  if (t.find("..") != std::string_view::npos) return false;
  for (char c : t) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-' || c == '/';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

struct Server::Impl {
  ServerSettings settings;
  SceneInfo scene;
  SnapshotSlot& slot;
  EventInbox& inbox;
  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  asio::steady_timer timer{ioc};
  std::thread thread;
  std::chrono::steady_clock::time_point next_frame{};
  const Snapshot* current = nullptr;  // the newest snapshot taken (valid until the next take())
  std::shared_ptr<const std::string> scene_message;
  std::size_t encode_capacity = 16384;
  std::uint16_t port = 0;

  struct Counters {
    std::atomic<std::uint64_t> frames{0}, repeated{0}, frames_sent{0}, frames_dropped{0}, clients_connected{0},
        clients_total{0}, messages{0}, events_accepted{0}, bad_json{0}, unknown_events{0}, events_not_accepted{0},
        inbox_full{0}, http_requests{0}, http_not_found{0};
    std::atomic<std::size_t> max_queue{0};
  } counters;

  class WsSession;
  std::set<std::shared_ptr<WsSession>> sessions;  // server thread only

  Impl(const ServerSettings& s, const SceneInfo& sc, SnapshotSlot& sl, EventInbox& in)
      : settings(s), scene(sc), slot(sl), inbox(in) {}

  // ---- WebSocket session: a bounded queue of frames, one write in flight. ----
  class WsSession : public std::enable_shared_from_this<WsSession> {
   public:
    WsSession(Impl& server, tcp::socket socket) : server_(server), ws_(std::move(socket)) {}
    void start(http::request<http::string_body> request) {
      ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
      ws_.auto_fragment(false);  // one frame per message
      ws_.read_message_max(64 * 1024);
      ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
        if (ec) return self->close();
        self->open_ = true;
        self->server_.counters.clients_connected.fetch_add(1);
        self->server_.counters.clients_total.fetch_add(1);
        self->push(self->server_.scene_message, false);
        self->read();
      });
    }
    // Queues a frame; when the queue is full, the oldest frame not being written is dropped (a stale state).
    void push(std::shared_ptr<const std::string> frame, bool droppable = true) {
      if (!open_) return;
      const std::size_t cap = std::max<std::size_t>(server_.settings.client_queue, 1);
      if (droppable && queue_.size() >= cap) {
        const std::size_t first = writing_ ? 1 : 0;
        for (std::size_t i = first; i < queue_.size(); ++i) {
          if (queue_[i].second) {
            queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
            server_.counters.frames_dropped.fetch_add(1);
            break;
          }
        }
      }
      queue_.emplace_back(std::move(frame), droppable);
      std::size_t m = server_.counters.max_queue.load();
      while (queue_.size() > m && !server_.counters.max_queue.compare_exchange_weak(m, queue_.size())) {
      }
      if (!writing_) write();
    }
    void close() {
      if (closed_) return;
      closed_ = true;
      if (open_) server_.counters.clients_connected.fetch_sub(1);
      open_ = false;
      beast::error_code ec;
      ws_.next_layer().close(ec);
      server_.sessions.erase(shared_from_this());
    }

   private:
    void write() {
      writing_ = true;
      ws_.text(true);
      ws_.async_write(asio::buffer(*queue_.front().first),
                      [self = shared_from_this()](beast::error_code ec, std::size_t) {
                        self->writing_ = false;
                        if (ec) return self->close();
                        self->server_.counters.frames_sent.fetch_add(1);
                        self->queue_.pop_front();
                        if (!self->queue_.empty()) self->write();
                      });
    }
    void read() {
      ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
        if (ec) return self->close();
        const std::string text = beast::buffers_to_string(self->in_.data());
        self->in_.consume(self->in_.size());
        self->server_.onMessage(*self, text);
        self->read();
      });
    }

    Impl& server_;
    websocket::stream<tcp::socket> ws_;
    beast::flat_buffer in_;
    std::deque<std::pair<std::shared_ptr<const std::string>, bool>> queue_;
    bool writing_ = false, open_ = false, closed_ = false;
  };

  void onMessage(WsSession& session, const std::string& text) {
    counters.messages.fetch_add(1);
    control::Event e;
    std::string error;
    const MessageKind kind = parseClientMessage(text, scene, e, error);
    std::string reply = "{\"type\":\"ack\",\"ok\":";
    switch (kind) {
      case MessageKind::kEvent:
        if (inbox.push(e)) {
          counters.events_accepted.fetch_add(1);
          reply += "true";
        } else {
          counters.inbox_full.fetch_add(1);
          reply += "false,\"error\":\"the runtime's event queue is full\"";
        }
        break;
      case MessageKind::kBadJson: counters.bad_json.fetch_add(1); break;
      case MessageKind::kUnknownEvent: counters.unknown_events.fetch_add(1); break;
      case MessageKind::kNotAccepted: counters.events_not_accepted.fetch_add(1); break;
    }
    if (kind != MessageKind::kEvent) {
      reply += "false,\"error\":\"";
      for (char c : error) {
        if (c == '"' || c == '\\') reply.push_back('\\');
        if (c == '\n') c = ' ';
        reply.push_back(c);
      }
      reply += "\"";
    }
    reply += "}";
    session.push(std::make_shared<const std::string>(std::move(reply)), false);
  }

  // ---- HTTP: the page's files, and the upgrade to /ws. ----
  class HttpSession : public std::enable_shared_from_this<HttpSession> {
   public:
    HttpSession(Impl& server, tcp::socket socket) : server_(server), socket_(std::move(socket)) {}
    void start() {
      http::async_read(socket_, buffer_, request_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
        if (!ec) self->handle();
      });
    }

   private:
    void handle() {
      server_.counters.http_requests.fetch_add(1);
      const std::string target(request_.target());
      if (websocket::is_upgrade(request_)) {
        if (target == "/ws") {
          auto ws = std::make_shared<WsSession>(server_, std::move(socket_));
          server_.sessions.insert(ws);
          ws->start(std::move(request_));
        }
        return;
      }
      std::string path = target.substr(0, target.find('?'));
      if (path == "/") path = "/index.html";
      if (request_.method() != http::verb::get || !safeTarget(path)) return notFound();
      http::file_body::value_type body;
      beast::error_code ec;
      body.open((server_.settings.web_root + path).c_str(), beast::file_mode::scan, ec);
      if (ec || !body.is_open()) return notFound();
      auto res = std::make_shared<http::response<http::file_body>>(http::status::ok, request_.version());
      res->set(http::field::content_type, mimeType(path));
      res->set(http::field::cache_control, "no-cache");
      res->body() = std::move(body);
      res->prepare_payload();
      res->keep_alive(false);
      http::async_write(socket_, *res, [self = shared_from_this(), res](beast::error_code, std::size_t) {
        beast::error_code ignored;
        self->socket_.shutdown(tcp::socket::shutdown_send, ignored);
      });
    }
    void notFound() {
      server_.counters.http_not_found.fetch_add(1);
      auto res = std::make_shared<http::response<http::string_body>>(http::status::not_found, request_.version());
      res->set(http::field::content_type, "text/plain");
      res->body() = "not found\n";
      res->prepare_payload();
      res->keep_alive(false);
      http::async_write(socket_, *res, [self = shared_from_this(), res](beast::error_code, std::size_t) {
        beast::error_code ignored;
        self->socket_.shutdown(tcp::socket::shutdown_send, ignored);
      });
    }
    Impl& server_;
    tcp::socket socket_;
    beast::flat_buffer buffer_;
    http::request<http::string_body> request_;
  };

  void accept() {
    acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
      if (ec) return;  // closed
      beast::error_code ignored;
      socket.set_option(tcp::no_delay(true), ignored);
      if (settings.socket_send_buffer > 0) {
        socket.set_option(asio::socket_base::send_buffer_size(settings.socket_send_buffer), ignored);
      }
      std::make_shared<HttpSession>(*this, std::move(socket))->start();
      accept();
    });
  }

  // The stream's clock: one frame every frame_interval on absolute deadlines. A thread woken late (a busy host)
  // catches up on up to 10 missed frames at once, so the rate holds on average; further behind, it starts afresh.
  void poll() {
    const auto interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(settings.frame_interval));
    const auto now = std::chrono::steady_clock::now();
    next_frame += interval;
    if (next_frame < now - 10 * interval) next_frame = now;
    timer.expires_at(next_frame);
    timer.async_wait([this](beast::error_code ec) {
      if (ec) return;
      const Snapshot* fresh = slot.take();
      if (fresh != nullptr) current = fresh;
      if (current != nullptr) {
        const std::uint64_t seq = counters.frames.fetch_add(1) + 1;
        if (fresh == nullptr) counters.repeated.fetch_add(1);
        std::string frame;
        frame.reserve(encode_capacity);
        encodeSnapshot(*current, seq, fresh == nullptr, frame);
        encode_capacity = std::max(encode_capacity, frame.size() + 1024);
        auto shared = std::make_shared<const std::string>(std::move(frame));
        for (const auto& session : std::set<std::shared_ptr<WsSession>>(sessions)) session->push(shared);
      }
      poll();
    });
  }
};

Server::Server(const ServerSettings& settings, const SceneInfo& scene, SnapshotSlot& slot, EventInbox& inbox)
    : impl_(std::make_unique<Impl>(settings, scene, slot, inbox)) {
  Impl& d = *impl_;
  if (d.settings.web_root.empty()) d.settings.web_root = defaultWebRoot();
  d.scene_message = std::make_shared<const std::string>(scene.json);
  beast::error_code ec;
  const auto address = asio::ip::make_address(d.settings.address, ec);
  if (ec) throw Error("console: bad address '" + d.settings.address + "': " + ec.message());
  const tcp::endpoint ep(address, d.settings.port);
  d.acceptor.open(ep.protocol(), ec);
  if (!ec) d.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) d.acceptor.bind(ep, ec);
  if (!ec) d.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    throw Error("console: cannot listen on " + d.settings.address + ":" + std::to_string(d.settings.port) + ": " +
                ec.message());
  }
  d.port = d.acceptor.local_endpoint(ec).port();
  d.accept();
  d.next_frame = std::chrono::steady_clock::now();
  d.poll();
  d.thread = std::thread([&d] {
    if (d.settings.thread_nice != 0) {  // this thread only (Linux: a thread's id is a process id for setpriority)
      (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), d.settings.thread_nice);
    }
    d.ioc.run();
  });
}

Server::~Server() {
  Impl& d = *impl_;
  asio::post(d.ioc, [&d] {
    beast::error_code ignored;
    d.acceptor.close(ignored);
    d.timer.cancel();
    for (const auto& s : std::set<std::shared_ptr<Impl::WsSession>>(d.sessions)) s->close();
    d.ioc.stop();
  });
  if (d.thread.joinable()) d.thread.join();
}

std::uint16_t Server::port() const noexcept { return impl_->port; }

ServerStatistics Server::statistics() const noexcept {
  const auto& c = impl_->counters;
  ServerStatistics s;
  s.frames = c.frames.load();
  s.repeated = c.repeated.load();
  s.frames_sent = c.frames_sent.load();
  s.frames_dropped = c.frames_dropped.load();
  s.clients_connected = c.clients_connected.load();
  s.clients_total = c.clients_total.load();
  s.messages = c.messages.load();
  s.events_accepted = c.events_accepted.load();
  s.bad_json = c.bad_json.load();
  s.unknown_events = c.unknown_events.load();
  s.events_not_accepted = c.events_not_accepted.load();
  s.inbox_full = c.inbox_full.load();
  s.http_requests = c.http_requests.load();
  s.http_not_found = c.http_not_found.load();
  s.max_queue = c.max_queue.load();
  return s;
}

}  // namespace locoman::console
