// The 2DSGG family: pair features and the rules on hand-built tracks, the shipped random-trees model,
// model-file errors, training round trips, the ONNX interface, and the stages through the harness.
#include "relations.hpp"

#include "testing/onnx_builder.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <Eigen/Core>
#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <set>
#include <sstream>
#include <tuple>

using namespace sgflow;
using namespace sgflow::sgg2d;

namespace {

const std::string kModel = std::string(SGFLOW_SOURCE_DIR) + "/examples/models/sgg2d_rtrees.yml.gz";

// A visible track whose observed 3D extent is the box [lo, hi] (base frame), seen by a camera in front
// of the table at about 0.7 m, with a matching image box.
msg::Track track(unsigned id, const std::string& cls, Eigen::Vector3d lo, Eigen::Vector3d hi) {
  msg::Track t;
  t.id = id;
  t.class_name = cls;
  t.visible = true;
  t.extent_min = {lo.x(), lo.y(), lo.z()};
  t.extent_max = {hi.x(), hi.y(), hi.z()};
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  t.position = t.position_now = {c.x(), c.y(), c.z()};
  t.depth = 0.7 + (c.x() - 0.5);
  // Image: u grows with -y, v grows with -z (the camera looks along +x from the robot).
  const double f = 500;
  t.box = {320 - f * hi.y() / t.depth, 240 - f * (hi.z() - 0.2) / t.depth, f * (hi.y() - lo.y()) / t.depth, f * (hi.z() - lo.z()) / t.depth};
  return t;
}

std::string verdict(PairClassifier& c, const msg::Track& a, const msg::Track& b) {
  const auto v = c.classify({pair_features(a, b)});
  return kRelations[static_cast<std::size_t>(v.at(0).relation)];
}

}  // namespace

TEST(Sgg2dGeometric, ReadsOnUnderInAndNextToFromObservedExtents) {
  const auto bottom = track(1, "red_block", {0.475, -0.025, 0.0}, {0.525, 0.025, 0.05});
  const auto top = track(2, "blue_block", {0.475, -0.025, 0.05}, {0.525, 0.025, 0.10});
  const auto bowl = track(3, "bowl", {0.57, 0.17, 0.0}, {0.83, 0.43, 0.07});
  const auto kiwi = track(4, "kiwi", {0.67, 0.27, 0.02}, {0.74, 0.33, 0.08});
  const auto beside = track(5, "green_block", {0.475, 0.06, 0.0}, {0.525, 0.11, 0.05});
  const auto far = track(6, "lemon", {0.9, -0.5, 0.0}, {0.97, -0.44, 0.06});
  GeometricClassifier g;
  EXPECT_EQ(verdict(g, top, bottom), "on");
  EXPECT_EQ(verdict(g, bottom, top), "under");
  EXPECT_EQ(verdict(g, kiwi, bowl), "in");
  EXPECT_EQ(verdict(g, beside, bottom), "next_to");
  EXPECT_EQ(verdict(g, bottom, beside), "next_to");
  EXPECT_EQ(verdict(g, far, bottom), "none");
}

TEST(Sgg2dLearned, TheShippedModelLoadsAndReadsTheBasicRelations) {
  auto model = ForestClassifier::load(kModel);
  const auto bottom = track(1, "red_block", {0.475, -0.025, 0.0}, {0.525, 0.025, 0.05});
  const auto top = track(2, "blue_block", {0.475, -0.025, 0.05}, {0.525, 0.025, 0.10});
  const auto far = track(6, "lemon", {0.9, -0.5, 0.0}, {0.97, -0.44, 0.06});
  EXPECT_EQ(verdict(*model, top, bottom), "on");
  EXPECT_EQ(verdict(*model, bottom, top), "under");
  EXPECT_EQ(verdict(*model, far, bottom), "none");
  const auto v = model->classify({pair_features(top, bottom)});
  EXPECT_GT(v[0].confidence, 0.5);
  EXPECT_LE(v[0].confidence, 1.0);
}

TEST(Sgg2dLearned, ModelFilesOfAnotherKindOrVersionAreRefusedClearly) {
  EXPECT_THROW(ForestClassifier::load("/nonexistent/model.yml.gz"), std::runtime_error);
  const std::string dir = ::testing::TempDir();
  std::ofstream(dir + "/other.yml") << "%YAML:1.0\n---\nsgflow_format: something-else\nversion: 1\n";
  std::ofstream(dir + "/future.yml") << "%YAML:1.0\n---\nsgflow_format: sgflow-sgg2d-rtrees\nversion: 99\nfeatures: 26\n";
  std::ofstream(dir + "/text.yml") << "just some text\n";
  // Found by tests/fuzz/fuzz_sgg2d_model: a top-level list made OpenCV's operator[] throw cv::Exception
  // (`isMap()`), which escaped the loader; a header field of the wrong type read as 0.
  std::ofstream(dir + "/list.yml") << "%YAML:1.0\n---\n- 1\n- 2\n";
  std::ofstream(dir + "/typed.yml") << "%YAML:1.0\n---\nsgflow_format: sgflow-sgg2d-rtrees\nversion: one\nfeatures: 26\n";
  // And one whose garbage made OpenCV's parser throw std::length_error (kept in the fuzz corpus).
  const std::string corpus = std::string(SGFLOW_SOURCE_DIR) + "/tests/fuzz/corpus/fuzz_sgg2d_model/regression_parser_length_error.yml";
  std::filesystem::copy_file(corpus, dir + "/length.yml", std::filesystem::copy_options::overwrite_existing);
  // And a forest headed `format: 2`, on which OpenCV's predict() read address 0x8 (fuzz_sgg2d_model in CI).
  std::filesystem::copy_file(std::string(SGFLOW_SOURCE_DIR) + "/tests/fuzz/corpus/fuzz_sgg2d_model/regression_format_2.yml", dir + "/format2.yml",
                             std::filesystem::copy_options::overwrite_existing);
  // And text with a NUL byte, on which OpenCV's YAML parser never returned (fuzz_sgg2d_model in CI: a
  // timeout), plain and gzip-compressed.
  const std::string nul = std::string(SGFLOW_SOURCE_DIR) + "/tests/fuzz/corpus/fuzz_sgg2d_model/regression_nul_byte_hang.yml";
  std::filesystem::copy_file(nul, dir + "/nul.yml", std::filesystem::copy_options::overwrite_existing);
  {
    std::ifstream in(nul, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_NE(bytes.find('\0'), std::string::npos);
    gzFile gz = gzopen((dir + "/nul.yml.gz").c_str(), "wb");
    ASSERT_NE(gz, nullptr);
    ASSERT_EQ(gzwrite(gz, bytes.data(), static_cast<unsigned>(bytes.size())), static_cast<int>(bytes.size()));
    gzclose(gz);
  }
  // And text without a NUL on which the parser did not return either (the document marker run into the
  // next key; fuzz_sgg2d_model): refused once a child process's parse of it misses its deadline.
  std::filesystem::copy_file(std::string(SGFLOW_SOURCE_DIR) + "/tests/fuzz/corpus/fuzz_sgg2d_model/regression_parser_hang.yml", dir + "/hang.yml",
                             std::filesystem::copy_options::overwrite_existing);
  for (const auto& [file, expect] : std::vector<std::pair<std::string, std::string>>{
           {"other.yml", "not an sgg2d random-trees model"}, {"future.yml", "version 99"}, {"text.yml", "text.yml"},
           {"list.yml", "not an sgg2d random-trees model"}, {"typed.yml", "version -1"}, {"length.yml", "not an OpenCV model file"}, {"format2.yml", "format 3"},
           {"nul.yml", "a NUL byte at offset 13"}, {"nul.yml.gz", "a NUL byte at offset 13"}, {"hang.yml", "did not finish reading it in 3 s of CPU"}}) {
    try {
      (void)ForestClassifier::load(dir + "/" + file);
      ADD_FAILURE() << file << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  }
}

TEST(Sgg2dLearned, TrainingSavingAndLoadingGiveTheSameVerdicts) {
  // Separable synthetic data: the label is which of the first five features is largest.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<std::array<float, kFeatures>> x;
  std::vector<int> y;
  for (int i = 0; i < 600; ++i) {
    std::array<float, kFeatures> f{};
    for (auto& v : f) v = u(rng);
    x.push_back(f);
    y.push_back(static_cast<int>(std::max_element(f.begin(), f.begin() + 5) - f.begin()));
  }
  ForestClassifier::TrainOptions o;
  o.trees = 30;
  auto model = ForestClassifier::train(x, y, o);
  const std::string path = ::testing::TempDir() + "/roundtrip.yml.gz";
  model->save(path, "test");
  auto loaded = ForestClassifier::load(path);
  const auto a = model->classify(x), b = loaded->classify(x);
  int right = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    EXPECT_EQ(a[k].relation, b[k].relation);
    right += a[k].relation == y[k] ? 1 : 0;
  }
  EXPECT_GT(right, 500);
  EXPECT_THROW(ForestClassifier::train({}, {}, o), std::invalid_argument);

  // Found by tests/fuzz/fuzz_sgg2d_model: OpenCV reads a forest whose split node lost its children, or
  // whose class labels are gone, and its predict() then reads out of bounds. The loader refuses both.
  const std::string text_path = ::testing::TempDir() + "/roundtrip.yml";
  model->save(text_path, "test");
  std::stringstream text;
  text << std::ifstream(text_path).rdbuf();
  const std::string good = text.str();
  const std::size_t last_node = good.rfind("\n            -\n");  // the last tree's last node (a leaf)
  ASSERT_NE(last_node, std::string::npos);
  const std::size_t labels = good.find("   class_labels:");
  ASSERT_NE(labels, std::string::npos);
  for (const auto& [name, bad, expect] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"childless.yml", good.substr(0, last_node + 1), "lack children"},
           {"unlabelled.yml", good.substr(0, labels) + good.substr(good.find('\n', labels) + 1), "class_labels"}}) {
    std::ofstream(::testing::TempDir() + "/" + name) << bad;
    try {
      (void)ForestClassifier::load(::testing::TempDir() + "/" + name);
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << name << ": " << e.what();
    }
  }
}

namespace {

// An ONNX relation model: scores = features[:, 0:5] (a Gemm with a selecting matrix, stored [out, in]
// with transB = 1 as PyTorch's Linear exports it).
std::string write_selector(const std::string& path, int outputs) {
  using namespace sgflow::testing::onnx;
  Tensor w{"W", {outputs, kFeatures}, std::vector<float>(static_cast<std::size_t>(kFeatures * outputs), 0.0F), {}};
  for (int k = 0; k < std::min(outputs, 5); ++k) w.floats[static_cast<std::size_t>(k * kFeatures + k)] = 1.0F;
  Tensor b{"B", {outputs}, std::vector<float>(static_cast<std::size_t>(outputs), 0.0F), {}};
  Model m;
  m.input_name = "pairs";
  m.input_dims = {-1, kFeatures};
  m.output_name = "scores";
  m.output_dims = {-1, outputs};
  m.initializers = {w, b};
  m.nodes = {Node{"Gemm", {"pairs", "W", "B"}, {"scores"}, {{"transB", std::int64_t{1}}}}};
  m.save(path);
  return path;
}

}  // namespace

TEST(Sgg2dOnnx, RunsAUsersModelAndChecksItsOutputWidth) {
  OnnxClassifier onnx(write_selector(::testing::TempDir() + "/selector.onnx", 5));
  std::array<float, kFeatures> f{};
  f[3] = 2.0F;  // "in" scores highest
  std::array<float, kFeatures> g{};
  g[1] = 1.0F;
  g[2] = 1.0F;  // a tie between on and next_to: the first wins, with confidence 1 / (4 + e^0 ...)
  const auto v = onnx.classify({f, g});
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].relation, 3);
  EXPECT_NEAR(v[0].confidence, 1.0 / (1.0 + 4.0 * std::exp(-2.0)), 1e-5);
  EXPECT_EQ(v[1].relation, 1);
  try {
    OnnxClassifier wrong(write_selector(::testing::TempDir() + "/wrong.onnx", 3));
    ADD_FAILURE() << "a model with 3 outputs was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("outputs 3 scores per pair"), std::string::npos) << e.what();
  }
}

TEST(Sgg2dStages, EmitOneLocalSceneGraphPerFrameOverVisibleTracks) {
  msg::Tracks frame;
  frame.view = 2;
  frame.tracks = {track(1, "red_block", {0.475, -0.025, 0.0}, {0.525, 0.025, 0.05}), track(2, "blue_block", {0.475, -0.025, 0.05}, {0.525, 0.025, 0.10}),
                  track(3, "lemon", {0.9, -0.5, 0.0}, {0.97, -0.44, 0.06})};
  msg::Tracks hidden = frame;
  hidden.tracks[1].visible = false;  // only red_block and lemon are in view: no relation
  for (const std::string& snippet : {"type: sgg2d.learned\nparams: {model: " + kModel + "}\n", std::string("type: sgg2d.geometric\n")}) {
    sgflow::testing::StageHarness h(snippet);
    h.feed("tracks", frame);
    h.feed("tracks", hidden);
    h.feed("tracks", msg::Tracks{});
    h.run();
    const auto out = h.values<msg::LocalSceneGraph>("graph");
    ASSERT_EQ(out.size(), 3u) << snippet;
    EXPECT_EQ(out[0].view, 2u);
    EXPECT_EQ(out[0].track_ids, (std::vector<std::uint32_t>{1, 2, 3}));
    bool on = false, under = false;
    for (const auto& t : out[0].triplets) {
      on = on || (t.subject == "blue_block#2" && t.relation == "on" && t.object == "red_block#1");
      under = under || (t.subject == "red_block#1" && t.relation == "under" && t.object == "blue_block#2");
      EXPECT_NE(t.subject, t.object);
    }
    EXPECT_TRUE(on && under) << snippet;
    EXPECT_EQ(out[1].track_ids.size(), 2u);
    EXPECT_TRUE(out[1].triplets.empty());
    EXPECT_TRUE(out[2].triplets.empty());
  }
}

TEST(Sgg2dStages, AMissingModelFailsAtOpenNamingTheFile) {
  sgflow::testing::StageHarness h("type: sgg2d.learned\nparams: {model: /nonexistent/sgg2d.yml.gz}\n");
  h.feed("tracks", msg::Tracks{});
  const auto& r = h.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("/nonexistent/sgg2d.yml.gz"), std::string::npos) << r.error;
}

// The interior check (issue 18, item 5) through the stage: a kiwi put down on the table in front of an
// open microwave, its centre inside the microwave's observed bounds (the door's pixels joined to the
// body), is "in" by the geometric rule; the check makes it next_to, because the kiwi stands below the
// microwave's 2 cm floor. A kiwi on that floor stays in; a kiwi in the bowl (8 mm floor) too.
TEST(Sgg2dStages, TheInteriorCheckTurnsAnInBesideTheContainersFloorIntoNextTo) {
  const std::string palette = std::string(SGFLOW_SOURCE_DIR) + "/examples/models/tabletop_palette.yaml";
  // Observed extents as the realistic profile gives them: the body's bottom 1.2 cm up (the foreground
  // cut and noise), the kiwi beside it 0.2 cm above that, the kiwi inside 1.6 cm above it.
  const auto microwave = track(1, "microwave", {0.35, -0.40, 0.012}, {0.93, 0.00, 0.26});
  const auto beside = track(2, "kiwi", {0.47, -0.18, 0.014}, {0.53, -0.14, 0.06});
  const auto inside = track(3, "kiwi", {0.70, -0.25, 0.028}, {0.77, -0.19, 0.085});
  const auto bowl = track(4, "bowl", {0.57, 0.17, 0.008}, {0.83, 0.43, 0.07});
  const auto fruit = track(5, "apple", {0.66, 0.26, 0.014}, {0.74, 0.34, 0.09});
  msg::Tracks frame;
  frame.tracks = {microwave, beside, inside, bowl, fruit};
  auto relations_of = [&](const std::string& snippet) {
    sgflow::testing::StageHarness h(snippet);
    h.feed("tracks", frame);
    h.run();
    std::set<std::string> out;
    const auto graphs = h.values<msg::LocalSceneGraph>("graph");  // kept: a range-for would not extend its life
    for (const auto& t : graphs.at(0).triplets) {
      if (t.object == "microwave#1" || t.object == "bowl#4") out.insert(t.subject + " " + t.relation + " " + t.object);
    }
    return out;
  };
  const auto plain = relations_of("type: sgg2d.geometric\n");
  EXPECT_TRUE(plain.count("kiwi#2 in microwave#1")) << "the case the check is for: the rule alone says in";
  const auto checked = relations_of("type: sgg2d.geometric\nparams: {interiors: " + palette + "}\n");
  EXPECT_FALSE(checked.count("kiwi#2 in microwave#1"));
  EXPECT_TRUE(checked.count("kiwi#2 next_to microwave#1"));
  EXPECT_TRUE(checked.count("kiwi#3 in microwave#1"));
  EXPECT_TRUE(checked.count("apple#5 in bowl#4"));
}

TEST(Sgg2dInterior, ReadsTheContainersOfAPaletteAndNamesTheLineOfABadEntry) {
  const auto check = InteriorCheck::load(std::string(SGFLOW_SOURCE_DIR) + "/examples/models/tabletop_palette.yaml");
  ASSERT_EQ(check.containers.size(), 3u);
  EXPECT_DOUBLE_EQ(check.containers.at("microwave").floor, 0.02);
  EXPECT_DOUBLE_EQ(check.containers.at("bowl").floor, 0.008);
  EXPECT_FALSE(check.containers.count("kiwi"));
  // Not a container: never "in", whatever the heights.
  const auto block = track(1, "red_block", {0.4, 0.0, 0.0}, {0.6, 0.2, 0.05});
  const auto kiwi = track(2, "kiwi", {0.47, 0.07, 0.03}, {0.53, 0.13, 0.09});
  EXPECT_FALSE(check.inside(kiwi, block));
  // Above the rim by more than 2 cm (on top of the microwave): not in.
  const auto microwave = track(3, "microwave", {0.6, -0.4, 0.01}, {0.92, 0.0, 0.26});
  EXPECT_FALSE(check.inside(track(4, "kiwi", {0.7, -0.2, 0.26}, {0.77, -0.14, 0.32}), microwave));
  auto error_of = [](const std::string& yaml) {
    try {
      (void)InteriorCheck::parse(yaml, "p.yaml");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("classes:\n  - {name: bowl}\n"), "p.yaml:1: no class has an `interior:` (sgflow sim palette writes them)");
  EXPECT_EQ(error_of("classes:\n  - {name: bowl, interior: {floor: -1}}\n"), "p.yaml:2: class 'bowl': interior floor must lie in 0..1 m");
  EXPECT_EQ(error_of("classes:\n  - {name: bowl, interior: {floor: deep}}\n"), "p.yaml:2: class 'bowl': interior floor must be a number of metres");
  EXPECT_EQ(error_of("classes:\n  - {name: bowl, interior: 3}\n"), "p.yaml:2: class 'bowl': interior is {floor: METRES}");
  EXPECT_EQ(error_of("fruit: []\n"), "p.yaml:1: a palette file is a mapping with a `classes:` list");
  EXPECT_NE(error_of("classes: [\n").find("p.yaml:"), std::string::npos);
  sgflow::testing::StageHarness missing("type: sgg2d.geometric\nparams: {interiors: /nonexistent/palette.yaml}\n");
  missing.feed("tracks", msg::Tracks{});
  const auto& r = missing.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("/nonexistent/palette.yaml"), std::string::npos) << r.error;
}
