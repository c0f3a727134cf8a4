#include "chat_client.hpp"

#include <curl/curl.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

namespace sgflow::llm {

namespace fs = std::filesystem;

namespace {

void init_curl_once() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

struct Exchange {
  std::string body;
  std::size_t limit = 0;
  bool overflow = false;
  double retry_after_s = -1;  // from the last response's Retry-After header
};

std::size_t on_body(char* data, std::size_t size, std::size_t count, void* user) {
  auto* x = static_cast<Exchange*>(user);
  const std::size_t n = size * count;
  if (x->body.size() + n > x->limit) {
    x->overflow = true;
    return 0;  // curl stops with CURLE_WRITE_ERROR
  }
  x->body.append(data, n);
  return n;
}

std::size_t on_header(char* data, std::size_t size, std::size_t count, void* user) {
  auto* x = static_cast<Exchange*>(user);
  const std::size_t n = size * count;
  std::string line(data, n);
  if (line.rfind("HTTP/", 0) == 0) x->retry_after_s = -1;  // a new response (after a redirect)
  std::string lower = line;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.rfind("retry-after:", 0) == 0) {
    // Seconds only; an HTTP date is read as "no hint" (the backoff applies).
    char* end = nullptr;
    const double v = std::strtod(line.c_str() + 12, &end);
    if (end != line.c_str() + 12 && v >= 0) x->retry_after_s = v;
  }
  return n;
}

std::string first_line(const std::string& s) {
  const std::string line = s.substr(0, s.find_first_of("\r\n"));
  return line.size() > 200 ? line.substr(0, 200) + "..." : line;
}

struct Attempt {
  int status = 0;
  CURLcode code = CURLE_OK;
  std::string transport_error;  // set when no HTTP response came
  Exchange x;
};

Attempt post_once(const Options& o, const std::string& body) {
  Attempt a;
  a.x.limit = o.max_reply_bytes;
  CURL* curl = curl_easy_init();
  if (curl == nullptr) {
    a.transport_error = "libcurl could not start a request";
    return a;
  }
  char curl_error[CURL_ERROR_SIZE] = {0};
  curl_slist* headers = nullptr;
  headers = curl_slist_append(headers, "Content-Type: application/json");
  headers = curl_slist_append(headers, "Accept: application/json");
  std::string auth;
  if (!o.api_key_env.empty()) {
    if (const char* key = std::getenv(o.api_key_env.c_str()); key != nullptr && *key != '\0') {
      auth = std::string("Authorization: Bearer ") + key;
      headers = curl_slist_append(headers, auth.c_str());
    }
  }
  curl_easy_setopt(curl, CURLOPT_URL, o.url.c_str());
  curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_REDIR_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 1L);
  curl_easy_setopt(curl, CURLOPT_MAXREDIRS, 3L);
  curl_easy_setopt(curl, CURLOPT_POSTREDIR, static_cast<long>(CURL_REDIR_POST_ALL));
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_USERAGENT, "sgflow/" SGFLOW_VERSION_STRING);
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(std::ceil(o.connect_timeout_s * 1000)));
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, static_cast<long>(std::ceil(o.timeout_s * 1000)));
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_body);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &a.x);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, on_header);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &a.x);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, curl_error);
  if (!o.ca_file.empty()) curl_easy_setopt(curl, CURLOPT_CAINFO, o.ca_file.c_str());
  a.code = curl_easy_perform(curl);
  long status = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
  a.status = static_cast<int>(status);
  if (a.code != CURLE_OK) {
    const std::string detail = curl_error[0] ? curl_error : curl_easy_strerror(a.code);
    const std::string host = o.url.substr(0, o.url.find('/', o.url.find("//") + 2));
    if (a.x.overflow) a.transport_error = "the reply is larger than max_reply_bytes (" + std::to_string(o.max_reply_bytes) + " bytes); refused";
    else if (a.code == CURLE_COULDNT_CONNECT) a.transport_error = "cannot connect to " + host.substr(host.find("//") + 2) + " (" + detail + ")";
    else if (a.code == CURLE_OPERATION_TIMEDOUT) a.transport_error = "no reply within " + std::to_string(o.timeout_s).substr(0, 6) + " s (" + detail + ")";
    else a.transport_error = detail;
    a.status = 0;
  }
  curl_slist_free_all(headers);
  // The Authorization line lived in `auth` and the header list only; neither outlives this call.
  std::fill(auth.begin(), auth.end(), '\0');
  curl_easy_cleanup(curl);
  return a;
}

bool retryable(const Attempt& a) {
  if (!a.transport_error.empty()) {
    switch (a.code) {
      case CURLE_COULDNT_CONNECT:
      case CURLE_COULDNT_RESOLVE_HOST:
      case CURLE_COULDNT_RESOLVE_PROXY:
      case CURLE_SEND_ERROR:
      case CURLE_RECV_ERROR:
      case CURLE_GOT_NOTHING:
      case CURLE_PARTIAL_FILE:
        return true;
      default:
        return false;  // timeouts (the budget is spent), TLS and certificate errors, oversized replies
    }
  }
  return a.status == 429 || (a.status >= 500 && a.status <= 599);
}

// 128 bits of FNV-1a (two 64-bit lanes with different offsets); collisions are harmless because the
// cache file keeps the whole request and is used only when it matches.
std::string digest(const std::string& text) {
  std::uint64_t a = 0xcbf29ce484222325ull, b = 0x84222325cbf29ce4ull;
  for (unsigned char c : text) {
    a = (a ^ c) * 0x100000001b3ull;
    b = (b ^ c) * 0x100000001b3ull;
    b ^= b >> 29;
  }
  char out[33];
  std::snprintf(out, sizeof out, "%016llx%016llx", static_cast<unsigned long long>(a), static_cast<unsigned long long>(b));
  return out;
}

std::string request_body(const Options& o, const std::vector<ChatMessage>& messages, const std::string& schema, bool with_schema) {
  nlohmann::json req;
  req["model"] = o.model;
  req["temperature"] = o.temperature;
  req["stream"] = false;
  req["messages"] = nlohmann::json::array();
  for (const auto& m : messages) req["messages"].push_back({{"role", m.role}, {"content", m.content}});
  if (with_schema) {
    req["response_format"] = {{"type", "json_schema"}, {"json_schema", {{"name", "reply"}, {"strict", true}, {"schema", nlohmann::json::parse(schema)}}}};
  }
  return req.dump();
}

// The identity of a request for the cache: the endpoint and the body (which holds model, temperature,
// messages and schema). Never the key.
std::string cache_identity(const Options& o, const std::vector<ChatMessage>& messages, const std::string& schema) {
  return o.url + "\n" + request_body(o, messages, schema, o.structured && !schema.empty());
}

bool read_cache(const Options& o, const std::string& key, const std::string& identity, std::string& text) {
  std::ifstream in(fs::path(o.cache_dir) / (key + ".json"));
  if (!in) return false;
  try {
    const auto j = nlohmann::json::parse(in);
    if (j.at("request").get<std::string>() != identity) return false;
    text = j.at("reply").get<std::string>();
    return true;
  } catch (const std::exception&) {
    return false;  // a damaged entry is a miss; the next reply overwrites it
  }
}

void write_cache(const Options& o, const std::string& key, const std::string& identity, const std::string& text) {
  std::error_code ec;
  fs::create_directories(o.cache_dir, ec);
  const fs::path final_path = fs::path(o.cache_dir) / (key + ".json");
  const fs::path tmp = final_path.string() + ".tmp" + std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id()));
  {
    std::ofstream out(tmp);
    if (!out) return;  // a cache that cannot be written costs a request next time, nothing else
    out << nlohmann::json{{"request", identity}, {"reply", text}}.dump(1) << "\n";
  }
  fs::rename(tmp, final_path, ec);
}

std::string content_of(const std::string& body, std::string& why) {
  try {
    const auto j = nlohmann::json::parse(body);
    const auto& content = j.at("choices").at(0).at("message").at("content");
    if (!content.is_string()) throw std::runtime_error("content is not a string");
    return content.get<std::string>();
  } catch (const std::exception& e) {
    why = e.what();
    return {};
  }
}

}  // namespace

std::string cache_key(const Options& o, const std::vector<ChatMessage>& messages, const std::string& schema) {
  return digest(cache_identity(o, messages, schema));
}

Reply chat(const Options& o, const std::vector<ChatMessage>& messages, const std::string& schema) {
  init_curl_once();
  Reply r;
  const std::string where = "LLM endpoint " + o.url;
  if (o.url.rfind("http://", 0) != 0 && o.url.rfind("https://", 0) != 0) {
    r.error = where + ": only http:// and https:// endpoints are supported";
    return r;
  }
  if (!schema.empty() && !nlohmann::json::accept(schema)) {
    r.error = where + ": the reply schema is not JSON";
    return r;
  }
  if (o.cache == Options::Cache::kRequire && o.cache_dir.empty()) {
    r.error = where + ": cache: require needs a cache_dir (it forbids any request)";
    return r;
  }
  const bool caching = !o.cache_dir.empty() && o.cache != Options::Cache::kOff;
  const std::string identity = caching ? cache_identity(o, messages, schema) : std::string();
  const std::string key = caching ? digest(identity) : std::string();
  if (caching && read_cache(o, key, identity, r.text)) {
    r.from_cache = true;
    return r;
  }
  if (caching && o.cache == Options::Cache::kRequire) {
    r.error = where + ": cache miss (key " + key + " in " + o.cache_dir + ") and cache: require forbids a request";
    return r;
  }
  if (o.deterministic) {
    std::fprintf(stderr, "[warn] %s: a deterministic run sends a request that %s: its reply may differ between runs "
                 "(cache_dir and a first run make it reproducible; cache: require refuses such requests)\n",
                 where.c_str(), caching ? ("misses the cache (key " + key + " in " + o.cache_dir + ")").c_str()
                         : o.cache_dir.empty() ? "no cache serves (no cache_dir)" : "no cache serves (cache: off)");
  }
  bool with_schema = o.structured && !schema.empty();
  double wait = o.backoff_s;
  for (int attempt = 0;; ++attempt) {
    const Attempt a = post_once(o, request_body(o, messages, schema, with_schema));
    ++r.tries;
    r.http_status = a.status;
    if (a.transport_error.empty() && a.status == 400 && with_schema && a.x.body.find("response_format") != std::string::npos) {
      // The server does not take structured output: ask again without it (the caller's parser checks).
      with_schema = false;
      r.structured_refused = true;
      --attempt;
      continue;
    }
    if (a.transport_error.empty() && a.status == 200) {
      std::string why;
      r.text = content_of(a.x.body, why);
      if (!why.empty()) {
        r.error = where + ": the reply is not a chat completion (" + why + "): " + first_line(a.x.body);
        r.text.clear();
        return r;
      }
      if (caching) write_cache(o, key, identity, r.text);
      return r;
    }
    if (!retryable(a) || attempt >= o.max_retries) {
      const std::string tries = r.tries > 1 ? " after " + std::to_string(r.tries) + " tries" : "";
      if (!a.transport_error.empty()) r.error = where + ": " + a.transport_error + tries;
      else r.error = where + ": HTTP " + std::to_string(a.status) + tries + ": " + first_line(a.x.body);
      return r;
    }
    const double pause = std::min(o.max_backoff_s, a.x.retry_after_s >= 0 ? a.x.retry_after_s : wait);
    std::this_thread::sleep_for(std::chrono::duration<double>(pause));
    wait *= 2;
  }
}

void bind_params(ParamBinder<Options>& b) {
  b.param("url", &Options::url, "chat-completions endpoint, http:// or https:// (default: a local server)");
  b.param("model", &Options::model, "model name sent with each request");
  b.param("api_key_env", &Options::api_key_env, "environment variable holding the API key (sent as a Bearer token when set; never logged)");
  b.param("connect_timeout", &Options::connect_timeout_s, "seconds to connect").range(0.01, 600.0);
  b.param("timeout", &Options::timeout_s, "seconds for one request, connection included").range(0.01, 3600.0);
  b.param("max_retries", &Options::max_retries, "retries on connection errors, 429 and 5xx, with exponential backoff from 0.5 s (Retry-After honoured)").range(0, 20);
  b.input_path("ca_file", &Options::ca_file, "extra CA bundle (PEM) trusted for https, e.g. a self-signed server's certificate");
  b.param("max_reply_bytes", &Options::max_reply_bytes, "larger replies are refused").range(1024, 1LL << 31);
  b.param("temperature", &Options::temperature, "sampling temperature").range(0.0, 2.0);
  b.param("structured", &Options::structured, "send the reply's JSON schema as response_format (OpenAI, vLLM, llama.cpp server); refused: asked again without");
  b.param("cache_dir", &Options::cache_dir, "reply cache folder, keyed by endpoint, model, parameters and messages ('' off)");
  b.choice("cache", &Options::cache, {{"use", Options::Cache::kUse}, {"off", Options::Cache::kOff}, {"require", Options::Cache::kRequire}},
           "use: read and write the cache; off: bypass it; require: a miss is an error (replays)");
}

Status check_options(const Options& o) {
  if (o.url.rfind("http://", 0) != 0 && o.url.rfind("https://", 0) != 0) {
    return Status::error("url '" + o.url + "': only http:// and https:// endpoints are supported");
  }
  if (!o.ca_file.empty() && !fs::exists(o.ca_file)) return Status::error("ca_file '" + o.ca_file + "' not found");
  if (o.cache == Options::Cache::kRequire && o.cache_dir.empty()) return Status::error("cache: require needs a cache_dir (it forbids any request)");
  return Status::ok();
}

void declare_params(Contract& c, const std::string& doc_prefix) { sgflow::declare_params(c, &bind_params, doc_prefix); }

Status options_from(const Params& p, Options& o) {
  ParamBinder<Options> reader(p, o);  // the bound fields; the others (backoff_s, ...) stay as they are
  bind_params(reader);
  return check_options(o);
}

}  // namespace sgflow::llm
