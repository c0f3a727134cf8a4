// The chat client every LLM backend shares (planner.llm, planner.building's llm backend, vtr.ground's llm
// backend): OpenAI-compatible chat completions over libcurl (http:// and https:// with the system's CA
// store, proxies from the usual environment variables), bounded waits, retries with exponential backoff
// on connection errors, 429 and 5xx (Retry-After honoured), the API key read from an environment
// variable only, optional structured output (response_format json_schema) and a reply cache on disk.
// It depends on no planner and no world.
#pragma once

#include <sgflow/stage.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace sgflow::llm {

struct Options {
  std::string url = "http://127.0.0.1:8080/v1/chat/completions";
  std::string model = "default";
  /// The environment variable holding the API key, sent as a Bearer token when set and non-empty. The key
  /// itself never enters a parameter, a log line, a cache file or an error message.
  std::string api_key_env = "OPENAI_API_KEY";
  double connect_timeout_s = 2;
  double timeout_s = 60;            // per request, connection included
  int max_retries = 3;              // retries after the first try, on connection errors, 429 and 5xx
  double backoff_s = 0.5;           // the first retry's wait; doubled each retry
  double max_backoff_s = 30;        // cap on each wait, Retry-After included
  std::string ca_file;              // extra CA bundle (PEM) for https, e.g. a self-signed server's
  std::size_t max_reply_bytes = 8u << 20;
  double temperature = 0;
  bool structured = false;          // send the reply's JSON schema, when the caller has one
  std::string cache_dir;            // reply cache ("" off)
  enum class Cache { kUse, kOff, kRequire } cache = Cache::kUse;  // kRequire: a miss is an error (replays)
  /// Set by the calling stage from Context::deterministic(): a request that misses the cache (or runs
  /// with no cache) is then announced on stderr, since its reply may differ between runs.
  bool deterministic = false;
};

struct ChatMessage {
  std::string role;  // system, user, assistant
  std::string content;
};

struct Reply {
  std::string text;         // the assistant's message; "" when `error` is set
  std::string error;        // names the endpoint, the HTTP status and the body's first line
  int http_status = 0;      // of the last try; 0 when no response came
  int tries = 0;            // requests sent (0 when served from the cache)
  bool from_cache = false;
  bool structured_refused = false;  // the server refused response_format; the reply came without it
};

/// One chat completion. `schema` (JSON text, may be empty) is the expected reply's JSON schema: sent as
/// response_format when `o.structured`; if the server refuses it (HTTP 400 naming response_format), the
/// request is sent again without it.
Reply chat(const Options& o, const std::vector<ChatMessage>& messages, const std::string& schema = "");

/// The cache key of a request: a hex digest of endpoint, model, temperature, schema and messages.
std::string cache_key(const Options& o, const std::vector<ChatMessage>& messages, const std::string& schema);

/// The shared stage parameters (url, model, api_key_env, connect_timeout, timeout, max_retries,
/// ca_file, max_reply_bytes, temperature, structured, cache_dir, cache), bound once for every LLM
/// backend: a stage whose settings hold an Options binds them with
/// `b.group(&Settings::llm, llm::bind_params, "llm: ")` (the prefix goes before each doc where the stage
/// has other backends) and checks them in open() with check_options().
void bind_params(ParamBinder<Options>& b);
/// What the parameters' ranges cannot say; an error names the parameter (an unsupported url scheme, a
/// missing ca_file).
Status check_options(const Options& o);
/// For a stage whose only parameters are these: declares them in `c` ...
void declare_params(Contract& c, const std::string& doc_prefix = "");
/// ... and reads them back, checked.
Status options_from(const Params& p, Options& out);

}  // namespace sgflow::llm
