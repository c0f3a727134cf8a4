#include "llm.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <regex>
#include <set>
#include <sstream>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace sgflow::planning {

namespace {

using Clock = std::chrono::steady_clock;

struct Url {
  std::string host, port = "80", path = "/";
};

bool parse_url(const std::string& url, Url& u, std::string& error) {
  const std::string scheme = "http://";
  if (url.rfind(scheme, 0) != 0) {
    error = "only http:// endpoints are supported (got '" + url + "'; put a TLS proxy in front of an https server)";
    return false;
  }
  std::string rest = url.substr(scheme.size());
  const auto slash = rest.find('/');
  if (slash != std::string::npos) {
    u.path = rest.substr(slash);
    rest.resize(slash);
  }
  const auto colon = rest.rfind(':');
  if (colon != std::string::npos) {
    u.port = rest.substr(colon + 1);
    rest.resize(colon);
  }
  u.host = rest;
  if (u.host.empty() || u.port.empty() || u.port.find_first_not_of("0123456789") != std::string::npos) {
    error = "malformed URL '" + url + "'";
    return false;
  }
  return true;
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  [[nodiscard]] int get() const { return fd_; }

 private:
  int fd_;
};

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left <= 0 ? 0 : static_cast<int>(std::min<long long>(left, 1 << 30));
}

}  // namespace

HttpResponse http_post(const std::string& url, const std::string& body, double connect_timeout_s, double timeout_s, const std::string& api_key) {
  HttpResponse r;
  Url u;
  if (!parse_url(url, u, r.error)) return r;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (const int rc = ::getaddrinfo(u.host.c_str(), u.port.c_str(), &hints, &res); rc != 0) {
    r.error = "cannot resolve '" + u.host + "': " + gai_strerror(rc);
    return r;
  }
  std::string last = "no address";
  int fd_raw = -1;
  for (addrinfo* a = res; a && fd_raw < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) {
      fd_raw = fd;
      break;
    }
    if (errno != EINPROGRESS) {
      last = std::strerror(errno);
      ::close(fd);
      continue;
    }
    pollfd p{fd, POLLOUT, 0};
    const int n = ::poll(&p, 1, static_cast<int>(connect_timeout_s * 1000));
    int err = 0;
    socklen_t len = sizeof err;
    if (n == 1 && ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) {
      fd_raw = fd;
      break;
    }
    last = n == 0 ? "connection timed out after " + std::to_string(connect_timeout_s) + " s" : std::strerror(err ? err : errno);
    ::close(fd);
  }
  ::freeaddrinfo(res);
  if (fd_raw < 0) {
    r.error = "cannot connect to " + u.host + ":" + u.port + ": " + last;
    return r;
  }
  Fd fd(fd_raw);
  std::ostringstream req;
  req << "POST " << u.path << " HTTP/1.1\r\nHost: " << u.host << ":" << u.port << "\r\nContent-Type: application/json\r\nAccept: application/json\r\n"
      << "Connection: close\r\nContent-Length: " << body.size() << "\r\n";
  if (!api_key.empty()) req << "Authorization: Bearer " << api_key << "\r\n";
  req << "\r\n" << body;
  const std::string out = req.str();
  const auto deadline = Clock::now() + std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000));
  std::size_t sent = 0;
  while (sent < out.size()) {
    pollfd p{fd.get(), POLLOUT, 0};
    if (::poll(&p, 1, remaining_ms(deadline)) != 1) {
      r.error = "timed out sending the request";
      return r;
    }
    const ssize_t n = ::send(fd.get(), out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) continue;
      r.error = std::string("send failed: ") + std::strerror(errno);
      return r;
    }
    sent += static_cast<std::size_t>(n);
  }
  std::string in;
  std::size_t header_end = std::string::npos, content_length = std::string::npos;
  char buf[16384];
  for (;;) {
    if (header_end != std::string::npos && content_length != std::string::npos && in.size() >= header_end + 4 + content_length) break;
    pollfd p{fd.get(), POLLIN, 0};
    const int pr = ::poll(&p, 1, remaining_ms(deadline));
    if (pr == 0) {
      r.error = "no reply within " + std::to_string(static_cast<int>(timeout_s)) + " s";
      return r;
    }
    if (pr < 0) {
      if (errno == EINTR) continue;
      r.error = std::string("poll failed: ") + std::strerror(errno);
      return r;
    }
    const ssize_t n = ::recv(fd.get(), buf, sizeof buf, 0);
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) continue;
      r.error = std::string("receive failed: ") + std::strerror(errno);
      return r;
    }
    if (n == 0) break;  // closed
    in.append(buf, static_cast<std::size_t>(n));
    if (in.size() > (64U << 20)) {
      r.error = "reply larger than 64 MiB";
      return r;
    }
    if (header_end == std::string::npos) {
      header_end = in.find("\r\n\r\n");
      if (header_end != std::string::npos) {
        std::string head = in.substr(0, header_end);
        std::transform(head.begin(), head.end(), head.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        if (const auto k = head.find("\r\ncontent-length:"); k != std::string::npos) content_length = std::strtoull(head.c_str() + k + 17, nullptr, 10);
        if (head.find("transfer-encoding: chunked") != std::string::npos) {
          r.error = "chunked replies are not supported (disable streaming)";
          return r;
        }
      }
    }
  }
  if (header_end == std::string::npos) {
    r.error = in.empty() ? "the server closed the connection without replying" : "malformed HTTP reply";
    return r;
  }
  if (std::sscanf(in.c_str(), "HTTP/%*d.%*d %d", &r.status) != 1) {
    r.error = "malformed HTTP status line";
    return r;
  }
  r.body = in.substr(header_end + 4);
  if (content_length != std::string::npos && r.body.size() < content_length) {
    r.error = "reply truncated (" + std::to_string(r.body.size()) + " of " + std::to_string(content_length) + " bytes)";
    return r;
  }
  return r;
}

std::string chat(const LlmOptions& o, const std::vector<ChatMessage>& messages, std::string& error) {
  nlohmann::json req;
  req["model"] = o.model;
  req["temperature"] = o.temperature;
  req["stream"] = false;
  req["messages"] = nlohmann::json::array();
  for (const auto& m : messages) req["messages"].push_back({{"role", m.role}, {"content", m.content}});
  const HttpResponse r = http_post(o.url, req.dump(), o.connect_timeout_s, o.timeout_s, o.api_key);
  if (!r.error.empty()) {
    error = "LLM endpoint " + o.url + ": " + r.error;
    return {};
  }
  if (r.status != 200) {
    error = "LLM endpoint " + o.url + ": HTTP " + std::to_string(r.status) + ": " + r.body.substr(0, 200);
    return {};
  }
  try {
    const auto j = nlohmann::json::parse(r.body);
    const auto& content = j.at("choices").at(0).at("message").at("content");
    if (!content.is_string()) throw std::runtime_error("content is not a string");
    return content.get<std::string>();
  } catch (const std::exception& e) {
    error = "LLM endpoint " + o.url + ": the reply is not a chat completion (" + std::string(e.what()) + "): " + r.body.substr(0, 200);
    return {};
  }
}

namespace {

std::string relations_text(const std::vector<Relation>& rs) {
  std::string s;
  for (const auto& r : rs) s += (s.empty() ? "" : ", ") + relation_text(r);
  return s.empty() ? "(none)" : s;
}

std::string objects_text(const std::vector<Object>& objects) {
  std::string s;
  for (const auto& o : objects) s += (s.empty() ? "" : ", ") + o.name;
  return s;
}

}  // namespace

std::string system_prompt() {
  return "You are the task planner of a robot arm at a table. Decompose the instruction into sub-tasks the robot can execute, each with "
         "the object relations expected after it, and the relations expected at the end.\n"
         "Actions: robot.pick_and_place(\"A\", \"B\") puts object A on or in B (B may be \"table\"); robot.open(\"A\") and "
         "robot.close(\"A\") operate a door (the microwave's door must be open to put something in it).\n"
         "Relations: object.on(\"A\", \"B\"), object.in(\"A\", \"B\"), object.under(\"A\", \"B\"), object.next_to(\"A\", \"B\").\n"
         "Use only the object names listed. Answer with nothing but lines of this form:\n"
         "robot.pick_and_place(\"kiwi_1\", \"bowl_1\")\n"
         "expect: object.in(\"kiwi_1\", \"bowl_1\")\n"
         "goal: object.in(\"kiwi_1\", \"bowl_1\")\n"
         "One robot line per sub-task, each followed by its expect line; one goal line at the end.";
}

std::string plan_prompt(const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed) {
  return "Instruction: " + instruction + "\nDetected objects: " + objects_text(objects) + "\nObserved relations: " + relations_text(observed) + "\n";
}

std::string replan_prompt(const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                          const std::vector<Relation>& wrong_results, const std::vector<Relation>& fail_reasons) {
  std::string s = "The last sub-task failed.\n";
  for (const auto& w : wrong_results) s += "Wrong result: " + relation_sentence(w) + ".\n";
  for (const auto& f : fail_reasons) s += "Fail reason: " + relation_sentence(f, true) + ".\n";
  return s + "Plan again from the current scene.\n" + plan_prompt(instruction, objects, observed);
}

ParsedReply parse_reply(const std::string& text, const std::vector<Object>& objects) {
  ParsedReply out;
  std::set<std::string> names{"table"};
  for (const auto& o : objects) names.insert(o.name);
  static const std::regex call(R"(^\s*(?:[-*]\s*|\d+[.):]\s*|T\d+\s*[:=]?\s*)?(robot|object)\.([a-z_]+)\s*\(([^)]*)\)\s*$)");
  static const std::regex arg(R"(\s*["']([^"']+)["']\s*)");
  static const std::set<std::string> relations = {"on", "in", "under", "next_to"};
  auto parse_call = [&](const std::string& s, std::string& kind, std::string& name, std::vector<std::string>& args, std::string& err) {
    std::smatch m;
    if (!std::regex_match(s, m, call)) {
      err = "'" + s + "' is not robot.action(\"A\", ...) or object.relation(\"A\", \"B\")";
      return false;
    }
    kind = m[1];
    name = m[2];
    args.clear();
    std::string list = m[3];
    std::stringstream ss(list);
    std::string piece;
    while (std::getline(ss, piece, ',')) {
      std::smatch a;
      if (!std::regex_match(piece, a, arg)) {
        err = "argument '" + piece + "' of '" + s + "' is not a quoted name";
        return false;
      }
      if (!names.count(a[1])) {
        err = "'" + std::string(a[1]) + "' in '" + s + "' is not a detected object (objects: " + objects_text(objects) + ")";
        return false;
      }
      args.push_back(a[1]);
    }
    return true;
  };
  auto relations_of = [&](const std::string& rest, std::vector<Relation>& into, int line) {
    // object.x("A", "B"), object.y(...): split at "), " boundaries.
    std::string r = rest;
    std::size_t start = 0;
    while (start < r.size()) {
      const auto close = r.find(')', start);
      if (close == std::string::npos) {
        if (r.find_first_not_of(" ,.;\t", start) != std::string::npos) {
          out.error = "line " + std::to_string(line) + ": unterminated relation '" + r.substr(start) + "'";
          return false;
        }
        break;
      }
      std::string one = r.substr(start, close + 1 - start);
      one.erase(0, one.find_first_not_of(" ,;\t"));
      std::string kind, name, err;
      std::vector<std::string> args;
      if (!parse_call(one, kind, name, args, err)) {
        out.error = "line " + std::to_string(line) + ": " + err;
        return false;
      }
      if (kind != "object" || !relations.count(name) || args.size() != 2) {
        out.error = "line " + std::to_string(line) + ": '" + one + "' is not a relation object.on/in/under/next_to(\"A\", \"B\")";
        return false;
      }
      into.push_back({args[0], name, args[1]});
      start = close + 1;
    }
    return true;
  };
  std::istringstream in(text);
  std::string line;
  int no = 0;
  bool goal_seen = false;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto b = line.find_first_not_of(" \t`");
    if (b == std::string::npos) continue;
    std::string l = line.substr(b);
    while (!l.empty() && (l.back() == '`' || l.back() == ' ')) l.pop_back();
    std::string lower = l;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (lower.rfind("expect:", 0) == 0 || lower.rfind("expected:", 0) == 0) {
      if (out.subtasks.empty()) {
        out.error = "line " + std::to_string(no) + ": an expect line before any robot line";
        return out;
      }
      if (!relations_of(l.substr(l.find(':') + 1), out.subtasks.back().expected, no)) return out;
      continue;
    }
    if (lower.rfind("goal:", 0) == 0 || lower.rfind("r*:", 0) == 0) {
      if (!relations_of(l.substr(l.find(':') + 1), out.goal, no)) return out;
      goal_seen = true;
      continue;
    }
    if (lower.find("robot.") == std::string::npos) {
      out.error = "line " + std::to_string(no) + ": '" + l + "' is neither a robot line, an expect line nor the goal line";
      return out;
    }
    std::string kind, name, err;
    std::vector<std::string> args;
    if (!parse_call(l, kind, name, args, err)) {
      out.error = "line " + std::to_string(no) + ": " + err;
      return out;
    }
    const std::size_t want = name == "pick_and_place" ? 2 : (name == "open" || name == "close") ? 1 : 0;
    if (want == 0) {
      out.error = "line " + std::to_string(no) + ": unknown action '" + name + "' (pick_and_place, open, close)";
      return out;
    }
    if (args.size() != want) {
      out.error = "line " + std::to_string(no) + ": " + name + " takes " + std::to_string(want) + " argument(s), got " + std::to_string(args.size());
      return out;
    }
    SubTask st;
    st.action = name;
    st.arguments = args;
    out.subtasks.push_back(std::move(st));
  }
  if (!goal_seen) {
    out.error = "no goal line (goal: object.rel(\"A\", \"B\"), ...)";
    return out;
  }
  out.goal = with_derived_under(out.goal);
  out.ok = true;
  return out;
}

LlmPlanResult plan_llm(const LlmOptions& o, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                       const std::vector<Relation>& wrong_results, const std::vector<Relation>& fail_reasons) {
  const auto t0 = Clock::now();
  LlmPlanResult out;
  std::vector<ChatMessage> messages = {{"system", system_prompt()},
                                       {"user", wrong_results.empty() && fail_reasons.empty()
                                                    ? plan_prompt(instruction, objects, observed)
                                                    : replan_prompt(instruction, objects, observed, wrong_results, fail_reasons)}};
  out.plan.status = PlanStatus::kBadInput;
  for (int attempt = 1; attempt <= std::max(1, o.max_attempts); ++attempt) {
    out.attempts = attempt;
    std::string error;
    const std::string reply = chat(o, messages, error);
    if (!error.empty()) {
      out.plan.reason = error;
      break;  // transport errors are not retried: the endpoint is down or too slow
    }
    out.transcript += "reply " + std::to_string(attempt) + ":\n" + reply + "\n";
    const ParsedReply p = parse_reply(reply, objects);
    if (p.ok) {
      out.plan.status = p.subtasks.empty() ? PlanStatus::kAlreadySatisfied : PlanStatus::kOk;
      out.plan.subtasks = p.subtasks;
      out.plan.goal = p.goal;
      out.plan.reason.clear();
      break;
    }
    out.plan.reason = "the LLM's reply was malformed after " + std::to_string(attempt) + " attempt(s): " + p.error;
    messages.push_back({"assistant", reply});
    messages.push_back({"user", "Your answer could not be used: " + p.error + ". Answer again, only in the required format."});
  }
  out.plan.planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return out;
}

}  // namespace sgflow::planning
