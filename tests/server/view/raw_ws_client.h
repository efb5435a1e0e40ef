// A minimal WebSocket client (RFC 6455) on a blocking socket, for tests and benchmarks that
// must control the reading themselves (a client that stops reading, a paced reader).
//
//   RawClient c(port);
//   c.Upgrade("/", "");                      // the response head: "HTTP/1.1 101 ..."
//   c.SendText(R"({"op":"subscribe",...})");
//   int op; std::string payload; c.ReadFrame(&op, &payload);
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdint>
#include <string>

namespace armplan::view::wstest {

// A minimal WebSocket client on a blocking socket (30 s receive timeout so a bug fails the test
// rather than hanging it).
class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    timeval tv{.tv_sec = 30, .tv_usec = 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    // A small receive buffer, so that a client that does not read fills up soon.
    int small = 16 * 1024;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    connected_ = connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~RawClient() {
    if (fd_ >= 0) close(fd_);
  }
  bool connected() const { return connected_; }

  // Sends the upgrade; returns the response head (status line and headers).
  std::string Upgrade(const std::string& target, const std::string& extra_headers,
                      bool with_subprotocol = true) {
    std::string req =
        "GET " + target +
        " HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
        "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        "Sec-WebSocket-Version: 13\r\n" +
        std::string(with_subprotocol ? "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n" : "") +
        extra_headers + "\r\n";
    SendAll(req);
    std::string head;
    char c;
    while (head.size() < 8192 && head.find("\r\n\r\n") == std::string::npos &&
           recv(fd_, &c, 1, 0) == 1) {
      head.push_back(c);
    }
    return head;
  }

  // One frame: opcode and payload (no fragmentation from this server). false on EOF/timeout.
  bool ReadFrame(int* opcode, std::string* payload) {
    unsigned char h[2];
    if (!ReadAll(h, 2)) return false;
    *opcode = h[0] & 0x0f;
    std::uint64_t len = h[1] & 0x7f;
    if (len == 126) {
      unsigned char b[2];
      if (!ReadAll(b, 2)) return false;
      len = (std::uint64_t{b[0]} << 8) | b[1];
    } else if (len == 127) {
      unsigned char b[8];
      if (!ReadAll(b, 8)) return false;
      len = 0;
      for (unsigned char x : b) len = (len << 8) | x;
    }
    payload->resize(len);
    return len == 0 || ReadAll(payload->data(), len);
  }

  // A masked text frame (clients must mask).
  void SendText(const std::string& text) {
    std::string f;
    f.push_back(static_cast<char>(0x81));
    if (text.size() < 126) {
      f.push_back(static_cast<char>(0x80 | text.size()));
    } else {
      f.push_back(static_cast<char>(0x80 | 126));
      f.push_back(static_cast<char>(text.size() >> 8));
      f.push_back(static_cast<char>(text.size() & 0xff));
    }
    const unsigned char mask[4] = {0x12, 0x34, 0x56, 0x78};
    f.append(reinterpret_cast<const char*>(mask), 4);
    for (std::size_t i = 0; i < text.size(); ++i) f.push_back(text[i] ^ mask[i % 4]);
    SendAll(f);
  }

 private:
  void SendAll(const std::string& s) {
    std::size_t done = 0;
    while (done < s.size()) {
      const ssize_t n = send(fd_, s.data() + done, s.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return;
      done += static_cast<std::size_t>(n);
    }
  }
  bool ReadAll(void* out, std::size_t n) {
    char* p = static_cast<char*>(out);
    while (n > 0) {
      const ssize_t got = recv(fd_, p, n, 0);
      if (got <= 0) return false;
      p += got;
      n -= static_cast<std::size_t>(got);
    }
    return true;
  }

  int fd_ = -1;
  bool connected_ = false;
};

}  // namespace armplan::view::wstest
