// Tests only: a scripted HTTP or HTTPS server on 127.0.0.1 (an ephemeral port) that answers each request
// with the next scripted reply (status, extra headers, body, delay) and keeps every request it got, so
// tests can count them. HTTPS uses a certificate the test makes with openssl at run time.
#pragma once

#include <openssl/err.h>
#include <openssl/ssl.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace sgflow::testing {

struct Scripted {
  int status = 200;
  std::string body;
  std::string headers;  // extra header lines, each ending in \r\n
  int delay_ms = 0;
};

/// A chat-completion body whose assistant message is `content`.
inline std::string completion(const std::string& content) {
  std::string escaped;
  for (char c : content) {
    if (c == '"' || c == '\\') escaped += '\\';
    if (c == '\n') {
      escaped += "\\n";
      continue;
    }
    escaped += c;
  }
  return R"({"choices":[{"index":0,"message":{"role":"assistant","content":")" + escaped + R"("}}]})";
}

class LoopbackServer {
 public:
  /// `cert`/`key`: PEM files for HTTPS; empty for plain HTTP. The last reply repeats once the script ends.
  LoopbackServer(std::vector<Scripted> script, const std::string& cert = "", const std::string& key = "") : script_(std::move(script)) {
    if (!cert.empty()) {
      ctx_ = SSL_CTX_new(TLS_server_method());
      if (ctx_ == nullptr || SSL_CTX_use_certificate_file(ctx_, cert.c_str(), SSL_FILETYPE_PEM) != 1 ||
          SSL_CTX_use_PrivateKey_file(ctx_, key.c_str(), SSL_FILETYPE_PEM) != 1) {
        throw std::runtime_error("LoopbackServer: cannot load the certificate " + cert);
      }
    }
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd_, 16) != 0) throw std::runtime_error("LoopbackServer: bind");
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~LoopbackServer() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    thread_.join();
    if (ctx_ != nullptr) SSL_CTX_free(ctx_);
  }
  LoopbackServer(const LoopbackServer&) = delete;
  LoopbackServer& operator=(const LoopbackServer&) = delete;

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] std::string url(const std::string& path = "/v1/chat/completions") const {
    return std::string(ctx_ ? "https" : "http") + "://127.0.0.1:" + std::to_string(port_) + path;
  }
  /// Every request, head and body, in arrival order.
  std::vector<std::string> requests() {
    std::lock_guard lock(m_);
    return requests_;
  }
  std::size_t count() { return requests().size(); }

 private:
  struct Connection {
    int fd;
    SSL* ssl;
    long read(char* buf, int n) { return ssl ? SSL_read(ssl, buf, n) : ::recv(fd, buf, static_cast<std::size_t>(n), 0); }
    void write(const std::string& s) {
      if (ssl) SSL_write(ssl, s.data(), static_cast<int>(s.size()));
      else (void)!::send(fd, s.data(), s.size(), MSG_NOSIGNAL);
    }
  };

  void serve() {
    std::size_t next = 0;
    while (!stop_) {
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) return;
      Connection conn{c, nullptr};
      if (ctx_ != nullptr) {
        conn.ssl = SSL_new(ctx_);
        SSL_set_fd(conn.ssl, c);
        if (SSL_accept(conn.ssl) != 1) {  // e.g. the client refused the certificate
          SSL_free(conn.ssl);
          ::close(c);
          continue;
        }
      }
      // One request per connection (the reply says Connection: close).
      std::string in;
      char buf[8192];
      std::size_t need = std::string::npos;
      while (true) {
        const auto he = in.find("\r\n\r\n");
        if (he != std::string::npos && need == std::string::npos) {
          auto k = in.find("Content-Length: ");
          if (k == std::string::npos) k = in.find("content-length: ");
          need = he + 4 + (k == std::string::npos ? 0 : std::stoul(in.substr(k + 16)));
        }
        if (need != std::string::npos && in.size() >= need) break;
        const long n = conn.read(buf, sizeof buf);
        if (n <= 0) break;
        in.append(buf, static_cast<std::size_t>(n));
      }
      if (!in.empty()) {
        {
          std::lock_guard lock(m_);
          requests_.push_back(in);
        }
        const Scripted r = next < script_.size() ? script_[next++] : script_.back();
        if (r.delay_ms) std::this_thread::sleep_for(std::chrono::milliseconds(r.delay_ms));
        conn.write("HTTP/1.1 " + std::to_string(r.status) + " Scripted\r\nContent-Type: application/json\r\nContent-Length: " +
                   std::to_string(r.body.size()) + "\r\n" + r.headers + "Connection: close\r\n\r\n" + r.body);
      }
      if (conn.ssl) {
        SSL_shutdown(conn.ssl);
        SSL_free(conn.ssl);
      }
      ::close(c);
    }
  }

  std::vector<Scripted> script_;
  SSL_CTX* ctx_ = nullptr;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex m_;
  std::vector<std::string> requests_;
};

}  // namespace sgflow::testing
