// The shared chat client against scripted loopback servers, plain and HTTPS (a self-signed certificate
// made with openssl for the test, trusted through ca_file): canned, malformed, slow, 429-then-ok and
// 500 replies, a redirect, an oversized reply, structured output refused, the cache, and the key that
// never leaves the Authorization header.
#include "chat_client.hpp"
#include "testing/loopback_server.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace fs = std::filesystem;
using namespace sgflow;
using sgflow::testing::completion;
using sgflow::testing::LoopbackServer;
using sgflow::testing::Scripted;

namespace {

const std::vector<llm::ChatMessage> kHello = {{"system", "be brief"}, {"user", "say hello"}};
constexpr const char* kKey = "sk-test-7f3c1e9a-never-logged";

fs::path scratch(const std::string& name) {
  const fs::path p = fs::path(sgflow::testing::scratch_dir("llm")) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A self-signed certificate for 127.0.0.1, made once per test program.
struct Certificate {
  std::string cert, key;
};
const Certificate& certificate() {
  static const Certificate c = [] {
    const fs::path dir = scratch("tls");
    Certificate out{(dir / "cert.pem").string(), (dir / "key.pem").string()};
    const std::string cmd = std::string(SGFLOW_OPENSSL) +
                            " req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 -subj /CN=127.0.0.1"
                            " -addext subjectAltName=IP:127.0.0.1 -keyout " + out.key + " -out " + out.cert + " >/dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("openssl could not make a test certificate");
    return out;
  }();
  return c;
}

llm::Options fast(const std::string& url) {
  llm::Options o;
  o.url = url;
  o.backoff_s = 0.01;
  o.timeout_s = 5;
  o.api_key_env = "SGFLOW_TEST_LLM_KEY";
  return o;
}

struct KeyInEnvironment {
  KeyInEnvironment() {
    ::setenv("SGFLOW_TEST_LLM_KEY", kKey, 1);
    ::setenv("no_proxy", "127.0.0.1,localhost", 1);  // a proxy from the environment never sees loopback tests
    ::setenv("NO_PROXY", "127.0.0.1,localhost", 1);
  }
};
const KeyInEnvironment g_key;

}  // namespace

TEST(ChatClient, HttpsWithTheTestCaAndTheKeyFromTheEnvironment) {
  const auto& c = certificate();
  LoopbackServer server({{200, completion("hello"), "", 0}}, c.cert, c.key);
  llm::Options o = fast(server.url());
  o.ca_file = c.cert;
  const llm::Reply r = llm::chat(o, kHello);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.text, "hello");
  EXPECT_EQ(r.tries, 1);
  ASSERT_EQ(server.count(), 1u);
  const std::string req = server.requests()[0];
  EXPECT_NE(req.find(std::string("Authorization: Bearer ") + kKey), std::string::npos);
  EXPECT_NE(req.find("\"say hello\""), std::string::npos);
  EXPECT_EQ(req.find("response_format"), std::string::npos);  // structured is off by default
}

TEST(ChatClient, AnUntrustedCertificateIsRefusedWithoutRetries) {
  const auto& c = certificate();
  LoopbackServer server({{200, completion("hello"), "", 0}}, c.cert, c.key);
  const llm::Reply r = llm::chat(fast(server.url()), kHello);  // the system CA store does not know it
  EXPECT_EQ(r.text, "");
  EXPECT_EQ(r.error.rfind("LLM endpoint " + server.url() + ": ", 0), 0u) << r.error;
  EXPECT_NE(r.error.find("certificate"), std::string::npos) << r.error;
  EXPECT_EQ(r.tries, 1);
}

TEST(ChatClient, RateLimitedThenOkHonoursRetryAfter) {
  LoopbackServer server({{429, R"({"error":"slow down"})", "Retry-After: 0\r\n", 0}, {200, completion("ok"), "", 0}});
  llm::Options o = fast(server.url());
  o.backoff_s = 5;  // would make the test slow: Retry-After: 0 must win
  const auto t0 = std::chrono::steady_clock::now();
  const llm::Reply r = llm::chat(o, kHello);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.text, "ok");
  EXPECT_EQ(r.tries, 2);
  EXPECT_EQ(server.count(), 2u);
}

TEST(ChatClient, ServerErrorsAreRetriedABoundedNumberOfTimesThenNamed) {
  LoopbackServer server({{500, "model not loaded\nsecond line", "", 0}});
  llm::Options o = fast(server.url());
  o.max_retries = 2;
  const llm::Reply r = llm::chat(o, kHello);
  EXPECT_EQ(r.error, "LLM endpoint " + server.url() + ": HTTP 500 after 3 tries: model not loaded");
  EXPECT_EQ(server.count(), 3u);
  EXPECT_EQ(r.error.find(kKey), std::string::npos);
}

TEST(ChatClient, AMalformedReplyIsNamedAndNotRetried) {
  LoopbackServer server({{200, "this is not json", "", 0}});
  const llm::Reply r = llm::chat(fast(server.url()), kHello);
  EXPECT_NE(r.error.find("the reply is not a chat completion"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("this is not json"), std::string::npos) << r.error;
  EXPECT_EQ(server.count(), 1u);
}

TEST(ChatClient, ASlowServerIsABoundedWait) {
  LoopbackServer server({{200, completion("late"), "", 1500}});
  llm::Options o = fast(server.url());
  o.timeout_s = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  const llm::Reply r = llm::chat(o, kHello);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.2);
  EXPECT_NE(r.error.find("no reply within 0.3"), std::string::npos) << r.error;
  EXPECT_EQ(r.tries, 1);  // a timeout has spent the budget: not retried
}

TEST(ChatClient, ARefusedConnectionIsRetriedThenNamed) {
  int port = 0;
  {
    LoopbackServer gone({{200, "", "", 0}});
    port = gone.port();
  }
  llm::Options o = fast("http://127.0.0.1:" + std::to_string(port) + "/v1/chat/completions");
  o.max_retries = 2;
  const llm::Reply r = llm::chat(o, kHello);
  EXPECT_NE(r.error.find("cannot connect to 127.0.0.1:" + std::to_string(port)), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("after 3 tries"), std::string::npos) << r.error;
}

TEST(ChatClient, ARedirectIsFollowedWithThePost) {
  LoopbackServer target({{200, completion("moved"), "", 0}});
  LoopbackServer server({{307, "", "Location: " + target.url("/v2/chat") + "\r\n", 0}});
  const llm::Reply r = llm::chat(fast(server.url()), kHello);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.text, "moved");
  ASSERT_EQ(target.count(), 1u);
  EXPECT_EQ(target.requests()[0].rfind("POST /v2/chat", 0), 0u);
  // The target is another host:port: libcurl drops the Authorization header there, so the key stays home.
  EXPECT_NE(server.requests()[0].find(std::string("Authorization: Bearer ") + kKey), std::string::npos);
  EXPECT_EQ(target.requests()[0].find(kKey), std::string::npos);
  EXPECT_NE(target.requests()[0].find("\"say hello\""), std::string::npos);
}

TEST(ChatClient, AReplyLargerThanTheLimitIsRefusedClearly) {
  LoopbackServer server({{200, completion(std::string(20000, 'x')), "", 0}});
  llm::Options o = fast(server.url());
  o.max_reply_bytes = 4096;
  const llm::Reply r = llm::chat(o, kHello);
  EXPECT_EQ(r.text, "");
  EXPECT_NE(r.error.find("larger than max_reply_bytes (4096 bytes)"), std::string::npos) << r.error;
  EXPECT_EQ(r.tries, 1);
}

TEST(ChatClient, StructuredOutputSendsTheSchemaAndFallsBackWhenRefused) {
  const std::string schema = R"({"type":"object","properties":{"plan":{"type":"array","items":{"type":"string"}}},"required":["plan"]})";
  LoopbackServer takes({{200, completion(R"({"plan":["a"]})"), "", 0}});
  llm::Options o = fast(takes.url());
  o.structured = true;
  llm::Reply r = llm::chat(o, kHello, schema);
  ASSERT_EQ(r.error, "");
  EXPECT_FALSE(r.structured_refused);
  EXPECT_NE(takes.requests()[0].find(R"("response_format":{"json_schema":{"name":"reply","schema":{)"), std::string::npos) << takes.requests()[0];
  LoopbackServer refuses({{400, R"({"error":"unknown field response_format"})", "", 0}, {200, completion("[\"a\"]"), "", 0}});
  o.url = refuses.url();
  r = llm::chat(o, kHello, schema);
  ASSERT_EQ(r.error, "");
  EXPECT_TRUE(r.structured_refused);
  ASSERT_EQ(refuses.count(), 2u);
  EXPECT_EQ(refuses.requests()[1].find("response_format"), std::string::npos);
  EXPECT_NE(llm::chat(o, kHello, "{not json").error.find("the reply schema is not JSON"), std::string::npos);
}

TEST(ChatClient, TheCacheServesARepeatedRequestWithoutSendingIt) {
  LoopbackServer server({{200, completion("first"), "", 0}, {200, completion("second"), "", 0}});
  llm::Options o = fast(server.url());
  o.cache_dir = scratch("cache").string();
  const llm::Reply a = llm::chat(o, kHello);
  const llm::Reply b = llm::chat(o, kHello);
  EXPECT_EQ(a.text, "first");
  EXPECT_EQ(b.text, "first");
  EXPECT_TRUE(b.from_cache);
  EXPECT_EQ(b.tries, 0);
  EXPECT_EQ(server.count(), 1u);
  // Another message, model or temperature is another entry.
  const llm::Reply c = llm::chat(o, {{"user", "say goodbye"}});
  EXPECT_EQ(c.text, "second");
  EXPECT_EQ(server.count(), 2u);
  EXPECT_NE(llm::cache_key(o, kHello, ""), llm::cache_key(o, {{"user", "say goodbye"}}, ""));
  llm::Options other = o;
  other.model = "another";
  EXPECT_NE(llm::cache_key(o, kHello, ""), llm::cache_key(other, kHello, ""));
  // off bypasses it; require refuses a miss and names the key.
  o.cache = llm::Options::Cache::kOff;
  EXPECT_EQ(llm::chat(o, kHello).text, "second");
  EXPECT_EQ(server.count(), 3u);
  o.cache = llm::Options::Cache::kRequire;
  EXPECT_TRUE(llm::chat(o, kHello).from_cache);
  const llm::Reply miss = llm::chat(o, {{"user", "never asked"}});
  EXPECT_NE(miss.error.find("cache miss (key " + llm::cache_key(o, {{"user", "never asked"}}, "") + " in "), std::string::npos) << miss.error;
  EXPECT_EQ(server.count(), 3u);
  // require without a cache folder would reach the model: refused before any request.
  llm::Options no_dir = o;
  no_dir.cache_dir.clear();
  EXPECT_NE(llm::chat(no_dir, kHello).error.find("cache: require needs a cache_dir"), std::string::npos);
  EXPECT_EQ(server.count(), 3u);
  // The key is in no cache file.
  for (const auto& f : fs::directory_iterator(o.cache_dir)) {
    std::ifstream in(f.path());
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(text.str().find(kKey), std::string::npos) << f.path();
  }
}

TEST(ChatClient, UnsupportedSchemesAreRefusedBeforeAnyRequest) {
  EXPECT_NE(llm::chat(fast("ftp://127.0.0.1/x"), kHello).error.find("only http:// and https:// endpoints are supported"), std::string::npos);
}

// The shared parameters through a stage: declared once, read back, checked at open; and the key is in no
// contract, documentation or error text, only its variable's name.
namespace {
class ChatStage : public Stage {
 public:
  static constexpr Input<msg::Text> kIn{"in"};
  static constexpr Output<msg::Text> kOut{"out"};
  static Contract contract() {
    Contract c("test: asks the endpoint the text of each message");
    c.input(kIn, "prompts");
    c.output(kOut, "replies");
    llm::declare_params(c);
    return c;
  }
  Status open(const Params& p) override { return llm::options_from(p, o_); }
  Status process(Context& ctx) override {
    o_.deterministic = ctx.deterministic();
    const llm::Reply r = llm::chat(o_, {{"user", ctx.get(kIn)->text}});
    if (!r.error.empty()) return Status::error(r.error);
    ctx.emit(kOut, msg::Text{r.text});
    return Status::ok();
  }

 private:
  llm::Options o_;
};

std::shared_ptr<PluginRegistry> registry_with_chat() {
  auto r = PluginRegistry::with_defaults();
  r->add_stage(stage_type<ChatStage>("test.chat"));
  return r;
}
}  // namespace

TEST(ChatClientParams, AStageReadsTheSharedParametersAndNeverSeesTheKey) {
  LoopbackServer server({{200, completion("hi"), "", 0}, {500, "boom", "", 0}});
  sgflow::testing::StageHarness h("type: test.chat\nparams: {url: \"" + server.url() + "\", api_key_env: SGFLOW_TEST_LLM_KEY}\n", registry_with_chat());
  h.feed("in", msg::Text{"hello"});
  h.run();
  ASSERT_EQ(h.values<msg::Text>("out").size(), 1u);
  EXPECT_EQ(h.values<msg::Text>("out")[0].text, "hi");
  EXPECT_NE(server.requests()[0].find(kKey), std::string::npos);
  std::string docs;
  for (const auto& p : ChatStage::contract().params) docs += p.name + " " + p.doc + " " + format_param(*p.default_value) + "\n";
  EXPECT_EQ(docs.find(kKey), std::string::npos);
  EXPECT_NE(docs.find("api_key_env"), std::string::npos);
  // A failing request: the run's error names the endpoint and the status, not the key.
  sgflow::testing::StageHarness failing("type: test.chat\nparams: {url: \"" + server.url() + "\", api_key_env: SGFLOW_TEST_LLM_KEY, max_retries: 0}\n",
                                        registry_with_chat());
  failing.feed("in", msg::Text{"hello"});
  const RunResult& result = failing.run();
  EXPECT_EQ(result.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(result.error.find("HTTP 500: boom"), std::string::npos) << result.error;
  EXPECT_EQ(result.error.find(kKey), std::string::npos);
  // A bad scheme or a missing CA file fails at open, naming the parameter.
  sgflow::testing::StageHarness bad("type: test.chat\nparams: {url: \"ftp://127.0.0.1/\"}\n", registry_with_chat());
  bad.feed("in", msg::Text{"x"});
  EXPECT_NE(bad.run().error.find("only http:// and https://"), std::string::npos);
  sgflow::testing::StageHarness no_ca("type: test.chat\nparams: {ca_file: /nonexistent/ca.pem}\n", registry_with_chat());
  no_ca.feed("in", msg::Text{"x"});
  EXPECT_NE(no_ca.run().error.find("ca_file"), std::string::npos);
}

// With --deterministic, a request the cache cannot serve is announced (its reply may differ between runs);
// one the cache serves is silent. Neither the announcement, the trace, the run's log nor its statistics
// hold the key.
TEST(ChatClientParams, ADeterministicRunSaysWhenItMissesTheCacheAndNeverShowsTheKey) {
  LoopbackServer server({{200, completion("hi"), "", 0}});
  const fs::path cache = scratch("deterministic_cache");
  fs::remove_all(cache);
  const fs::path trace = scratch("deterministic_trace") / "trace.json";
  const std::string stage = "type: test.chat\nparams: {url: \"" + server.url() + "\", api_key_env: SGFLOW_TEST_LLM_KEY, cache_dir: '" +
                            cache.string() + "'}\n";
  auto run_once = [&](bool deterministic) {
    sgflow::testing::StageHarness h(stage, registry_with_chat());
    h.feed("in", msg::Text{"hello"});
    RunOptions o = sgflow::testing::StageHarness::deterministic_options();
    o.deterministic = deterministic;
    o.trace_path = trace.string();
    ::testing::internal::CaptureStderr();
    const RunResult r = h.run(o);
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    std::ifstream in(trace);
    const std::string traced((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_FALSE(traced.empty());
    EXPECT_EQ(traced.find(kKey), std::string::npos) << "the key is in the trace";
    EXPECT_EQ(err.find(kKey), std::string::npos) << "the key is on stderr";
    for (const auto& s : r.stages) {
      for (const auto& [name, value] : s.counters) EXPECT_EQ(name.find(kKey), std::string::npos);
    }
    return err;
  };
  const std::string first = run_once(true);  // a miss: announced, naming the cache
  EXPECT_NE(first.find("a deterministic run sends a request that misses the cache"), std::string::npos) << first;
  EXPECT_NE(first.find(cache.string()), std::string::npos) << first;
  EXPECT_EQ(server.count(), 1u);
  const std::string second = run_once(true);  // served from the cache: nothing to say, nothing sent
  EXPECT_EQ(second.find("deterministic run"), std::string::npos) << second;
  EXPECT_EQ(server.count(), 1u);
  fs::remove_all(cache);
  const std::string free_run = run_once(false);  // not deterministic: a miss is ordinary
  EXPECT_EQ(free_run.find("deterministic run"), std::string::npos) << free_run;
  EXPECT_EQ(server.count(), 2u);
}
