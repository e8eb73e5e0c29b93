#pragma once
// A minimal blocking WebSocket (RFC 6455) and HTTP client on POSIX sockets for the console's tests: written
// independently of the server (no Beast), so that a test checks the server against the protocol, not against its
// own library. Text frames only; client frames are masked as the RFC requires.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>

namespace locoman::testing {

class RawSocket {
 public:
  RawSocket(std::uint16_t port, int receive_buffer = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd_ < 0) throw std::runtime_error("socket()");
    if (receive_buffer > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("connect()");
  }
  ~RawSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawSocket(const RawSocket&) = delete;
  RawSocket& operator=(const RawSocket&) = delete;
  void sendAll(const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) throw std::runtime_error("send()");
      off += static_cast<std::size_t>(n);
    }
  }
  // Reads exactly n bytes, waiting at most timeout_ms for each chunk; false on timeout or close.
  bool readExact(void* out, std::size_t n, int timeout_ms) {
    auto* p = static_cast<unsigned char*>(out);
    std::size_t got = 0;
    while (got < n) {
      if (buffered_ > 0) {
        const std::size_t k = std::min(n - got, buffered_);
        std::memcpy(p + got, buf_ + start_, k);
        start_ += k;
        buffered_ -= k;
        got += k;
        continue;
      }
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, timeout_ms) <= 0) return false;
      const ssize_t r = ::recv(fd_, buf_, sizeof buf_, 0);
      if (r <= 0) return false;
      start_ = 0;
      buffered_ = static_cast<std::size_t>(r);
    }
    return true;
  }
  // Reads up to and including "\r\n\r\n".
  std::string readHeaders(int timeout_ms) {
    std::string h;
    char c;
    while (h.size() < 65536 && readExact(&c, 1, timeout_ms)) {
      h.push_back(c);
      if (h.size() >= 4 && h.compare(h.size() - 4, 4, "\r\n\r\n") == 0) break;
    }
    return h;
  }
  std::string readAll(int timeout_ms) {
    std::string s;
    char c;
    while (readExact(&c, 1, timeout_ms)) s.push_back(c);
    return s;
  }
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  int fd_ = -1;
  unsigned char buf_[65536];
  std::size_t start_ = 0, buffered_ = 0;
};

/// \brief GET `target`: the whole response (headers and body; the server closes after it).
inline std::string httpGet(std::uint16_t port, const std::string& target) {
  RawSocket s(port);
  s.sendAll("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  return s.readAll(5000);
}

class WsClient {
 public:
  explicit WsClient(std::uint16_t port, int receive_buffer = 0) : s_(port, receive_buffer) {
    s_.sendAll("GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
    const std::string h = s_.readHeaders(5000);
    // RFC 6455's example key has this accept value.
    if (h.rfind("HTTP/1.1 101", 0) != 0 || h.find("s3pPLMBiTxaQ9kYGzzhZRbK+xOo=") == std::string::npos) {
      throw std::runtime_error("WebSocket handshake failed: " + h);
    }
  }
  /// \brief The next text message (nullopt on timeout or close).
  std::optional<std::string> read(int timeout_ms = 5000) {
    unsigned char h[2];
    if (!s_.readExact(h, 2, timeout_ms)) return std::nullopt;
    const int opcode = h[0] & 0x0f;
    std::uint64_t len = h[1] & 0x7f;
    if (len == 126) {
      unsigned char e[2];
      if (!s_.readExact(e, 2, timeout_ms)) return std::nullopt;
      len = (std::uint64_t{e[0]} << 8) | e[1];
    } else if (len == 127) {
      unsigned char e[8];
      if (!s_.readExact(e, 8, timeout_ms)) return std::nullopt;
      len = 0;
      for (unsigned char b : e) len = (len << 8) | b;
    }
    std::string payload(static_cast<std::size_t>(len), '\0');
    if (len > 0 && !s_.readExact(payload.data(), payload.size(), timeout_ms)) return std::nullopt;
    if (opcode == 0x8) return std::nullopt;        // close
    if (opcode != 0x1) return read(timeout_ms);    // ping/pong: skip
    if ((h[0] & 0x80) == 0) throw std::runtime_error("fragmented message");
    return payload;
  }
  void send(const std::string& text) {
    std::string f;
    f.push_back(static_cast<char>(0x81));
    const unsigned char mask[4] = {0x12, 0x34, 0x56, 0x78};
    if (text.size() < 126) {
      f.push_back(static_cast<char>(0x80 | text.size()));
    } else {
      f.push_back(static_cast<char>(0x80 | 126));
      f.push_back(static_cast<char>((text.size() >> 8) & 0xff));
      f.push_back(static_cast<char>(text.size() & 0xff));
    }
    for (unsigned char m : mask) f.push_back(static_cast<char>(m));
    for (std::size_t i = 0; i < text.size(); ++i) f.push_back(static_cast<char>(text[i] ^ mask[i % 4]));
    s_.sendAll(f);
  }

 private:
  RawSocket s_;
};

}  // namespace locoman::testing
