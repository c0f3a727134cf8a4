// Tests only: a loopback chat-completion server with canned replies (a status, an assistant text or a
// raw body, an optional delay) that records the request bodies it got. Shared by the tests of every
// stage with an LLM backend (planner.llm, planner.building, vtr.ground); the sockets are
// LoopbackServer's (loopback_server.hpp), plain HTTP.
#pragma once

#include "testing/loopback_server.hpp"

#include <string>
#include <vector>

namespace sgflow::testing {

struct Canned {
  int status = 200;
  std::string content;        // the assistant's text (wrapped in a chat completion), or
  std::string raw;            // a raw body sent as is
  int delay_ms = 0;
};

class CannedServer {
 public:
  explicit CannedServer(const std::vector<Canned>& replies) : server_(script(replies)) {}

  [[nodiscard]] std::string url() const { return server_.url(); }
  /// The body of every request, in arrival order.
  std::vector<std::string> requests() {
    std::vector<std::string> bodies;
    for (const auto& r : server_.requests()) {
      const auto head_end = r.find("\r\n\r\n");
      bodies.push_back(head_end == std::string::npos ? std::string() : r.substr(head_end + 4));
    }
    return bodies;
  }

 private:
  static std::vector<Scripted> script(const std::vector<Canned>& replies) {
    std::vector<Scripted> out;
    for (const auto& c : replies) out.push_back(Scripted{c.status, c.raw.empty() ? completion(c.content) : c.raw, "", c.delay_ms});
    return out;
  }
  LoopbackServer server_;
};

}  // namespace sgflow::testing
