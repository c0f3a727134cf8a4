// ParamBinder: one bind function declares a stage's parameters in its contract (names, types, defaults
// from the settings struct, ranges, choices, docs) and reads them in open() by the same names; a name
// bound twice makes the contract throw, which the loader reports.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace sgflow;

namespace {

struct LibraryOptions {  // a library's own options struct, bound in place through a base
  int threads = 2;
  double tolerance = 0.25;
};
void bind_library(ParamBinder<LibraryOptions>& b) { b.param("tolerance", &LibraryOptions::tolerance, "relative tolerance"); }

struct Endpoint {  // options several stages share, bound as a group
  std::string url = "http://127.0.0.1:8080";
  double timeout = 5;
};
void bind_endpoint(ParamBinder<Endpoint>& b) {
  b.param("url", &Endpoint::url, "where to send requests");
  b.param("timeout", &Endpoint::timeout, "seconds per request").range(0.1, 60);
}

enum class Mode { kFast, kExact };

struct Settings : LibraryOptions {
  bool verbose = true;
  std::int64_t count = 10;
  std::uint64_t seed = 7;
  float gain = 0.1f;
  std::string label = "x";
  std::vector<int> rows{0, 1};
  std::vector<double> weights{0.5};
  std::vector<std::string> tags;
  Mode mode = Mode::kExact;
  std::string model;
  std::string table;
  std::size_t episode = 0;
  Endpoint endpoint;
  int unbound = 42;  // no parameter: keeps its default
};

void bind_settings(ParamBinder<Settings>& b) {
  b.param("verbose", &Settings::verbose, "log every value");
  b.param("count", &Settings::count, "values to emit").range(0, 1e9);
  b.param("seed", &Settings::seed, "random seed").at_least(0);
  b.param("gain", &Settings::gain, "factor on every value");
  b.param("threads", &Settings::threads, "workers").range(1, 64);
  b.group(bind_library);  // the base's own bind function
  b.param("label", &Settings::label, "x or y").one_of({"x", "y"});
  b.param("rows", &Settings::rows, "rows to visit").at_least(0);
  b.param("weights", &Settings::weights, "one weight per row");
  b.param("tags", &Settings::tags, "free-form tags");
  b.choice("mode", &Settings::mode, {{"fast", Mode::kFast}, {"exact", Mode::kExact}}, "fast or exact");
  b.required_input_path("model", &Settings::model, "model file");
  b.input_path("table", &Settings::table, "lookup table ('' none)");
  b.required("episode", &Settings::episode, "episode id");
  b.group(&Settings::endpoint, bind_endpoint, "llm: ");
}

Contract declared() {
  Contract c("test");
  declare_params(c, &bind_settings);
  return c;
}

template <class T>
T default_of(const ParamSpec& s) {
  EXPECT_TRUE(s.default_value.has_value()) << s.name;
  return s.default_value ? std::get<T>(*s.default_value) : T{};
}

}  // namespace

TEST(ParamBinder, DeclaresNamesTypesDefaultsRangesAndDocsInBindOrder) {
  const Contract c = declared();
  std::vector<std::string> names;
  for (const auto& s : c.params) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"verbose", "count", "seed", "gain", "threads", "tolerance", "label", "rows", "weights", "tags",
                                             "mode", "model", "table", "episode", "url", "timeout"}));
  auto spec = [&](std::string_view name) -> const ParamSpec& {
    const ParamSpec* s = c.find_param(name);
    EXPECT_NE(s, nullptr) << name;
    return *s;
  };

  EXPECT_EQ(spec("verbose").type, ParamType::kBool);
  EXPECT_TRUE(default_of<bool>(spec("verbose")));
  EXPECT_EQ(spec("verbose").doc, "log every value");
  EXPECT_FALSE(spec("verbose").min.has_value());

  EXPECT_EQ(spec("count").type, ParamType::kInt);
  EXPECT_EQ(default_of<std::int64_t>(spec("count")), 10);
  EXPECT_EQ(spec("count").min, 0.0);
  EXPECT_EQ(spec("count").max, 1e9);
  EXPECT_EQ(spec("count").doc, "values to emit");

  EXPECT_EQ(spec("seed").type, ParamType::kInt);  // unsigned fields are int parameters too
  EXPECT_EQ(default_of<std::int64_t>(spec("seed")), 7);
  EXPECT_EQ(spec("seed").min, 0.0);
  EXPECT_FALSE(spec("seed").max.has_value());

  EXPECT_EQ(spec("gain").type, ParamType::kReal);
  EXPECT_EQ(default_of<double>(spec("gain")), 0.1);  // a float's default as written, not 0.10000000149
  EXPECT_EQ(format_param(*spec("gain").default_value), "0.1");

  EXPECT_EQ(spec("threads").type, ParamType::kInt);  // a field of the base struct
  EXPECT_EQ(default_of<std::int64_t>(spec("threads")), 2);
  EXPECT_EQ(spec("threads").max, 64.0);
  EXPECT_EQ(default_of<double>(spec("tolerance")), 0.25);

  EXPECT_EQ(spec("label").type, ParamType::kString);
  EXPECT_EQ(default_of<std::string>(spec("label")), "x");
  EXPECT_EQ(spec("label").choices, (std::vector<std::string>{"x", "y"}));

  EXPECT_EQ(spec("rows").type, ParamType::kIntList);
  EXPECT_EQ(default_of<std::vector<std::int64_t>>(spec("rows")), (std::vector<std::int64_t>{0, 1}));
  EXPECT_EQ(spec("rows").min, 0.0);
  EXPECT_EQ(spec("weights").type, ParamType::kRealList);
  EXPECT_EQ(default_of<std::vector<double>>(spec("weights")), std::vector<double>{0.5});
  EXPECT_EQ(spec("tags").type, ParamType::kStringList);
  EXPECT_TRUE(default_of<std::vector<std::string>>(spec("tags")).empty());

  EXPECT_EQ(spec("mode").type, ParamType::kString);  // a choice: the names, the default's name
  EXPECT_EQ(default_of<std::string>(spec("mode")), "exact");
  EXPECT_EQ(spec("mode").choices, (std::vector<std::string>{"fast", "exact"}));
  EXPECT_EQ(spec("mode").doc, "fast or exact");

  EXPECT_EQ(spec("model").type, ParamType::kString);
  EXPECT_TRUE(spec("model").required());
  EXPECT_EQ(spec("model").doc, "model file");
  EXPECT_FALSE(spec("table").required());
  EXPECT_EQ(default_of<std::string>(spec("table")), "");
  EXPECT_EQ(spec("episode").type, ParamType::kInt);
  EXPECT_TRUE(spec("episode").required());

  EXPECT_EQ(default_of<std::string>(spec("url")), "http://127.0.0.1:8080");  // the group's, with its prefix
  EXPECT_EQ(spec("url").doc, "llm: where to send requests");
  EXPECT_EQ(spec("timeout").doc, "llm: seconds per request");
  EXPECT_EQ(spec("timeout").min, 0.1);
  EXPECT_EQ(spec("timeout").max, 60.0);
}

TEST(ParamBinder, ReadsEveryBoundFieldByTheSameNames) {
  const auto dir = test::temp_dir("binder");
  std::ofstream(dir / "weights.bin") << "w";
  Params p({{"verbose", false},
            {"count", std::int64_t{3}},
            {"seed", std::int64_t{99}},
            {"gain", 2.5},
            {"threads", std::int64_t{8}},
            {"tolerance", std::int64_t{1}},  // an int given for a real
            {"label", std::string("y")},
            {"rows", std::vector<std::int64_t>{4, 2}},
            {"weights", std::vector<double>{0.25, 0.75}},
            {"tags", std::vector<std::string>{"a", "b"}},
            {"mode", std::string("fast")},
            {"model", std::string("weights.bin")},
            {"table", std::string("")},
            {"episode", std::int64_t{12}},
            {"url", std::string("https://example.org")},
            {"timeout", 9.0}});
  p.set_base_dir(dir.string());
  const Settings s = read_params(p, &bind_settings);
  EXPECT_FALSE(s.verbose);
  EXPECT_EQ(s.count, 3);
  EXPECT_EQ(s.seed, 99u);
  EXPECT_EQ(s.gain, 2.5f);
  EXPECT_EQ(s.threads, 8);
  EXPECT_EQ(s.tolerance, 1.0);
  EXPECT_EQ(s.label, "y");
  EXPECT_EQ(s.rows, (std::vector<int>{4, 2}));
  EXPECT_EQ(s.weights, (std::vector<double>{0.25, 0.75}));
  EXPECT_EQ(s.tags, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(s.mode, Mode::kFast);
  EXPECT_EQ(s.model, (dir / "weights.bin").lexically_normal().string());  // resolved beside the graph file
  EXPECT_EQ(s.table, "");
  EXPECT_EQ(s.episode, 12u);
  EXPECT_EQ(s.endpoint.url, "https://example.org");
  EXPECT_EQ(s.endpoint.timeout, 9.0);
  EXPECT_EQ(s.unbound, 42);
  std::filesystem::remove_all(dir);
}

TEST(ParamBinder, AValueItsFieldCannotHoldIsRefusedOnRead) {
  struct Narrow {
    std::uint8_t level = 1;
  };
  void (*bind)(ParamBinder<Narrow>&) = [](ParamBinder<Narrow>& b) { b.param("level", &Narrow::level, "0 to 255"); };
  EXPECT_EQ(read_params(Params({{"level", std::int64_t{200}}}), bind).level, 200);
  try {
    read_params(Params({{"level", std::int64_t{300}}}), bind);
    FAIL() << "300 read into a uint8_t";
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("parameter 'level' is 300, outside what its field holds [0, 255]"), std::string::npos) << e.what();
  }
}

namespace {

// A stage whose settings come from the binder, to run through the loader and the scheduler.
class BoundStage : public Stage {
 public:
  struct Settings {
    std::int64_t count = 10;
    double rate = 0.5;
    bool loud = false;
    std::vector<std::string> names{"a"};
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("count", &Settings::count, "how many").range(0, 100);
    b.param("rate", &Settings::rate, "how fast").at_least(0);
    b.param("loud", &Settings::loud, "say so");
    b.param("names", &Settings::names, "who");
  }
  static constexpr Input<msg::Int> kIn{"in"};
  static Contract contract() {
    Contract c("test: remembers its settings");
    c.input(kIn, "anything");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override;
  Status process(Context&) override { return Status::ok(); }
};

BoundStage::Settings last_read;  // what the last BoundStage::open() read

Status BoundStage::open(const Params& p) {
  last_read = read_params(p, &bind);
  return Status::ok();
}

// Names "count" twice: once by hand, once in its group. The contract throws; the loader says why.
class TwiceStage : public Stage {
 public:
  struct Inner {
    std::int64_t count = 1;
  };
  struct Settings {
    std::int64_t count = 1;
    Inner inner;
  };
  static void bind_inner(ParamBinder<Inner>& b) { b.param("count", &Inner::count, "again"); }
  static void bind(ParamBinder<Settings>& b) {
    b.param("count", &Settings::count, "how many");
    b.group(&Settings::inner, bind_inner);
  }
  static Contract contract() {
    Contract c("test: names a parameter twice");
    declare_params(c, &bind);
    return c;
  }
  Status process(Context&) override { return Status::stop(); }
};

std::shared_ptr<PluginRegistry> registry() {
  auto r = test::test_registry();
  r->add_stage(stage_type<BoundStage>("test.bound"));
  r->add_stage(stage_type<TwiceStage>("test.twice"));
  return r;
}

std::vector<Diagnostic> problems(const std::string& yaml) {
  try {
    Pipeline::from_string(yaml, "g.yaml", registry());
  } catch (const ValidationError& e) {
    return e.diagnostics();
  }
  return {};
}

}  // namespace

TEST(ParamBinder, AStageReadsWhatTheGraphSetsAndTheLoaderChecksTheBoundContract) {
  auto p = Pipeline::from_string(
      "stages:\n  n: {type: core.counter, params: {count: 1}}\n  b: {type: test.bound, params: {count: 7, loud: true, names: [x, y]}, inputs: {in: n.out}}\n",
      "g.yaml", registry());
  const auto r = p->run(test::options_with(1));
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(last_read.count, 7);
  EXPECT_EQ(last_read.rate, 0.5);  // the default
  EXPECT_TRUE(last_read.loud);
  EXPECT_EQ(last_read.names, (std::vector<std::string>{"x", "y"}));

  const auto d = problems("stages:\n  n: {type: core.counter}\n  b: {type: test.bound, params: {cuont: 7, rate: -1}, inputs: {in: n.out}}\n");
  ASSERT_EQ(d.size(), 2u) << ValidationError(d).what();
  const std::string all = ValidationError(d).what();
  EXPECT_NE(all.find("has no parameter 'cuont'"), std::string::npos) << all;
  EXPECT_NE(all.find("did you mean 'count'"), std::string::npos) << all;
  EXPECT_NE(all.find("invalid 'rate': -1 (must be at least 0)"), std::string::npos) << all;
}

TEST(ParamBinder, ANameBoundTwiceIsReportedAtContractTime) {
  try {
    TwiceStage::contract();
    FAIL() << "a parameter declared twice";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "parameter 'count' is declared twice");
  }
  const auto d = problems("stages:\n  t: {type: test.twice}\n");
  ASSERT_EQ(d.size(), 1u) << (d.empty() ? "no problem reported" : ValidationError(d).what());
  EXPECT_NE(d[0].message.find("the contract of type 'test.twice' threw: parameter 'count' is declared twice"), std::string::npos) << d[0].str();

  Contract by_hand("test");  // Contract::param() checks the same
  by_hand.param<std::int64_t>("n", 1, "first");
  EXPECT_THROW(by_hand.param<std::int64_t>("n", 2, "second"), std::logic_error);
}

TEST(ParamBinder, AChoiceWhoseDefaultIsNoneOfItsChoicesIsAContractError) {
  struct Odd {
    Mode mode = Mode::kFast;
  };
  void (*bind)(ParamBinder<Odd>&) = [](ParamBinder<Odd>& b) { b.choice("mode", &Odd::mode, {{"exact", Mode::kExact}}, "exact only"); };
  Contract c("test");
  try {
    declare_params(c, bind);
    FAIL() << "a default outside the choices";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "parameter 'mode': its field's default is none of its choices");
  }
}
