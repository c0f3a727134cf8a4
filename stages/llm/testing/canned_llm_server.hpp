// Tests only: a loopback HTTP server that answers chat-completion requests with canned replies (a
// status, an assistant text or a raw body, an optional delay) and records the requests it got. Shared
// by the tests of every stage with an LLM backend (planner.llm, vtr.ground).
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace sgflow::testing {

struct Canned {
  int status = 200;
  std::string content;        // the assistant's text (wrapped in a chat completion), or
  std::string raw;            // a raw body sent as is
  int delay_ms = 0;
};

class CannedServer {
 public:
  explicit CannedServer(std::vector<Canned> replies) : replies_(std::move(replies)) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd_, 8) != 0) throw std::runtime_error("bind");
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~CannedServer() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    thread_.join();
  }
  [[nodiscard]] std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1/chat/completions"; }
  std::vector<std::string> requests() {
    std::lock_guard lock(m_);
    return requests_;
  }

 private:
  void serve() {
    std::size_t next = 0;
    while (!stop_) {
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) return;
      std::string in;
      char buf[4096];
      std::size_t need = std::string::npos;
      while (true) {
        const auto he = in.find("\r\n\r\n");
        if (he != std::string::npos && need == std::string::npos) {
          const auto k = in.find("Content-Length: ");
          need = he + 4 + (k == std::string::npos ? 0 : std::stoul(in.substr(k + 16)));
        }
        if (need != std::string::npos && in.size() >= need) break;
        const ssize_t n = ::recv(c, buf, sizeof buf, 0);
        if (n <= 0) break;
        in.append(buf, static_cast<std::size_t>(n));
      }
      {
        std::lock_guard lock(m_);
        requests_.push_back(in.substr(in.find("\r\n\r\n") + 4));
      }
      const Canned r = next < replies_.size() ? replies_[next++] : replies_.back();
      if (r.delay_ms) std::this_thread::sleep_for(std::chrono::milliseconds(r.delay_ms));
      std::string body = r.raw;
      if (body.empty()) {
        std::string esc;
        for (char ch : r.content) {
          if (ch == '"' || ch == '\\') esc += '\\';
          if (ch == '\n') {
            esc += "\\n";
            continue;
          }
          esc += ch;
        }
        body = "{\"choices\": [{\"message\": {\"role\": \"assistant\", \"content\": \"" + esc + "\"}}]}";
      }
      const std::string out = "HTTP/1.1 " + std::to_string(r.status) + " OK\r\nContent-Type: application/json\r\nContent-Length: " +
                              std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
      ::send(c, out.data(), out.size(), MSG_NOSIGNAL);
      ::close(c);
    }
  }

  std::vector<Canned> replies_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex m_;
  std::vector<std::string> requests_;
};

}  // namespace sgflow::testing
