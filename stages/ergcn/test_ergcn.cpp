// E-RGCN: every gradient against central differences, sub-graph construction (eq. 3) and alphas (eq. 5),
// training on separable data, the weights format and its errors, the dataset format.
#include "ergcn.hpp"
#include "unify.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

using namespace sgflow::ergcn;

namespace {

Node node(unsigned id, const std::string& cls, double t0, double t1, Eigen::Vector3d p, const std::string& truth) {
  Node n;
  n.id = id;
  n.class_name = cls;
  n.t_start = t0;
  n.t_end = t1;
  n.position = p;
  n.truth = truth;
  return n;
}

// A sweep of 4 s in which the camera loses red block A and re-tracks it as id 4.
Graph small_graph() {
  Graph g;
  g.source = "test";
  g.nodes = {node(1, "red_block", 0.0, 1.5, {0.50, 0.00, 0.025}, "red_block_1"), node(2, "red_block", 0.0, 4.0, {0.50, 0.20, 0.025}, "red_block_2"),
             node(3, "bowl", 0.5, 4.0, {0.60, -0.2, 0.035}, "bowl_1"), node(4, "red_block", 2.0, 4.0, {0.51, 0.01, 0.025}, "red_block_1"),
             node(5, "kiwi", 1.0, 1.0, {0.60, -0.2, 0.05}, "kiwi_1")};
  g.edges = {{1, 2, 1, 0.5, 0.9}, {2, 1, 1, 0.5, 0.9}, {5, 3, 2, 1.0, 0.8}, {4, 2, 1, 3.0, 0.9}, {2, 4, 1, 3.0, 0.7}, {1, 3, 1, 1.0, 0.6}};
  g.pairs = candidate_pairs(g.nodes);
  return g;
}

std::vector<int> labels(const Graph& g) {
  std::vector<int> y;
  for (const auto& p : g.pairs) y.push_back(p.y);
  return y;
}

// Feeds one view to an ergcn.unify harness: its frame, its tracks and an empty local graph.
void feed_view(sgflow::testing::StageHarness& h, const sgflow::msg::RgbdFrame& f, const sgflow::msg::Tracks& t) {
  h.feed("frames", f);
  h.feed("tracks", t);
  h.feed("graph", sgflow::msg::LocalSceneGraph{});
}

}  // namespace

TEST(Ergcn, CandidatePairsAreSameClassDifferentIdsLabelledByIdentity) {
  const Graph g = small_graph();
  ASSERT_EQ(g.pairs.size(), 3u);  // (1,2), (1,4), (2,4): the three red blocks
  int positives = 0;
  for (const auto& p : g.pairs) {
    EXPECT_LT(p.s, p.o);
    positives += p.y;
    if (p.s == 1 && p.o == 4) {
      EXPECT_EQ(p.y, 1);
    }
  }
  EXPECT_EQ(positives, 1);
}

TEST(Ergcn, SubGraphsFollowTheSortedIntervalEndPoints) {
  const Graph g = small_graph();
  const Prepared p = prepare(g, class_vocabulary({g}), true);
  // End points 0, 0.5, 1, 1.5, 2, 4: five intervals.
  ASSERT_EQ(p.subs.size(), 5u);
  // [0, 0.5]: ids 1 and 2 (indices 0, 1); [1.5, 2]: only id 2 and the bowl; [2, 4]: 2, bowl, 4.
  EXPECT_EQ(p.subs[0].members, (std::vector<int>{0, 1}));
  EXPECT_EQ(p.subs[3].members, (std::vector<int>{1, 2}));
  EXPECT_EQ(p.subs[4].members, (std::vector<int>{1, 2, 3}));
  // The kiwi, seen at one instant, belongs to no sub-graph.
  EXPECT_TRUE(p.member[4].empty());
  // alphas: softmax of durations over the sub-graphs a node is in; id 2 is in all five.
  double z = 0;
  for (const double d : {0.5, 0.5, 0.5, 0.5, 2.0}) z += std::exp(d);
  ASSERT_EQ(p.member[1].size(), 5u);
  EXPECT_NEAR(p.member[1][4].second, std::exp(2.0) / z, 1e-12);
  // The next_to edge 4 -> 2 observed at t = 3 lies in [2, 4] only, with its inverse.
  const auto& links = p.subs[4].links;
  ASSERT_EQ(links[1].size(), 2u);  // next_to both ways: 2<-4 and 4<-2
  EXPECT_EQ(links[1 + kBaseRelations].size(), 2u);
  // Without sub-graphs: one graph with every node.
  const Prepared whole = prepare(g, class_vocabulary({g}), false);
  ASSERT_EQ(whole.subs.size(), 1u);
  EXPECT_EQ(whole.subs[0].members.size(), 5u);
}

class ErgcnGradient : public ::testing::TestWithParam<int> {};

TEST_P(ErgcnGradient, MatchesCentralDifferencesForEveryParameter) {
  const int variant = GetParam();
  Config c;
  c.mlp = (variant & 1) != 0;
  c.subgraphs = (variant & 2) != 0;
  c.l1 = (variant & 4) != 0;
  c.augment = (variant & 8) != 0;
  c.pair_distance = (variant & 16) != 0;
  c.hidden = 5;
  c.bases = 2;
  c.seed = 11 + static_cast<std::uint64_t>(variant);
  Graph g = small_graph();
  // Every pair of nodes as a sample (labels from identity), so that every parameter gets a gradient.
  g.pairs.clear();
  for (unsigned a = 1; a <= 5; ++a) {
    for (unsigned b = a + 1; b <= 5; ++b) g.pairs.push_back({a, b, (a == 1 && b == 4) ? 1 : ((a + b) % 3 == 0 ? 1 : 0)});
  }
  Model m(c, class_vocabulary({g}));
  // Move the biases away from zero so that ReLUs are not all at their kink.
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0.0, 0.3);
  for (std::size_t k = 0; k < m.parameters().values.size(); ++k) {
    for (long i = 0; i < m.parameters().values[k].size(); ++i) m.parameters().values[k].data()[i] += nd(rng);
  }
  const Prepared p = prepare(g, m.classes(), c.subgraphs);
  const std::vector<int> y = labels(g);
  std::vector<Eigen::MatrixXd> grad;
  for (const auto& v : m.parameters().values) grad.push_back(Eigen::MatrixXd::Zero(v.rows(), v.cols()));
  m.loss(p, p.index_of_pair_s, p.index_of_pair_o, y, &grad);
  int checked = 0;
  for (std::size_t k = 0; k < m.parameters().values.size(); ++k) {
    auto& v = m.parameters().values[k];
    for (long i = 0; i < v.size(); ++i) {
      const double keep = v.data()[i], h = 1e-6;
      v.data()[i] = keep + h;
      const double up = m.loss(p, p.index_of_pair_s, p.index_of_pair_o, y, nullptr);
      v.data()[i] = keep - h;
      const double down = m.loss(p, p.index_of_pair_s, p.index_of_pair_o, y, nullptr);
      v.data()[i] = keep;
      const double numeric = (up - down) / (2 * h);
      EXPECT_NEAR(grad[k].data()[i], numeric, 1e-6 + 1e-4 * std::abs(numeric)) << m.parameters().names[k] << "[" << i << "] variant " << variant;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

INSTANTIATE_TEST_SUITE_P(AllTableIIComponents, ErgcnGradient, ::testing::Range(0, 32));  // value 16 (bit 4): pair_distance

namespace {

// Synthetic sweeps: objects of two classes, some re-tracked under a second id later in the sweep with a
// nearby position (a positive pair); distinct objects of one class stand apart (negatives).
std::vector<Graph> synthetic(int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Graph> out;
  for (int g = 0; g < count; ++g) {
    Graph gr;
    gr.source = "synthetic " + std::to_string(g);
    unsigned id = 1;
    for (int o = 0; o < 4; ++o) {
      const std::string cls = o % 2 ? "kiwi" : "red_block";
      const Eigen::Vector3d p(0.3 + 0.5 * u(rng), -0.4 + 0.8 * u(rng), 0.03);
      const std::string truth = cls + "_" + std::to_string(o);
      if (u(rng) < 0.5) {
        const double cut = 1.0 + 2.0 * u(rng);
        gr.nodes.push_back(node(id++, cls, 0.0, cut, p, truth));
        gr.nodes.push_back(node(id++, cls, cut + 0.5, 4.0, p + Eigen::Vector3d(0.01 * u(rng), 0.01 * u(rng), 0), truth));
      } else {
        gr.nodes.push_back(node(id++, cls, 0.0, 4.0, p, truth));
      }
    }
    gr.pairs = candidate_pairs(gr.nodes);
    out.push_back(std::move(gr));
  }
  return out;
}

double accuracy(const Model& m, const std::vector<Graph>& graphs) {
  int right = 0, total = 0;
  for (const auto& g : graphs) {
    const Prepared p = prepare(g, m.classes(), m.config().subgraphs);
    const Eigen::MatrixXd e = m.embed(p);
    for (std::size_t k = 0; k < g.pairs.size(); ++k) {
      right += (m.probability(e, p.index_of_pair_s[k], p.index_of_pair_o[k], &p) > 0.5) == (g.pairs[k].y == 1) ? 1 : 0;
      ++total;
    }
  }
  return static_cast<double>(right) / total;
}

// A model of the given width trained on the graphs' pairs.
Model trained(const std::vector<Graph>& data, int hidden, int epochs, TrainReport* report = nullptr) {
  Config c;
  c.hidden = hidden;
  c.epochs = epochs;
  c.learning_rate = 0.01;
  Model m(c, class_vocabulary(data));
  std::vector<Prepared> prepared;
  std::vector<std::vector<int>> s, o, y;
  for (const auto& g : data) {
    prepared.push_back(prepare(g, m.classes(), c.subgraphs));
    s.push_back(prepared.back().index_of_pair_s);
    o.push_back(prepared.back().index_of_pair_o);
    y.push_back(labels(g));
  }
  const TrainReport r = train(m, prepared, s, o, y);
  if (report) *report = r;
  return m;
}

}  // namespace

TEST(Ergcn, LearnsToTellDuplicatesFromDistinctObjects) {
  const auto train_set = synthetic(60, 1), test_set = synthetic(30, 2);
  TrainReport r;
  const Model m = trained(train_set, 16, 120, &r);
  EXPECT_LT(r.loss_per_epoch.back(), r.loss_per_epoch.front());
  EXPECT_GT(accuracy(m, test_set), 0.9);
}

TEST(Ergcn, TheWeightsFileRoundTripsAndRefusesOtherVersionsAndShapes) {
  Config c;
  c.hidden = 6;
  const Graph g = small_graph();
  Model m(c, class_vocabulary({g}));
  const std::string path = ::testing::TempDir() + "/ergcn_test.model";
  m.save(path);
  const Model back = Model::load(path);
  const Prepared p = prepare(g, m.classes(), true);
  EXPECT_NEAR((m.embed(p) - back.embed(p)).norm(), 0.0, 1e-12);
  EXPECT_EQ(back.classes(), m.classes());

  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string v2 = ::testing::TempDir() + "/ergcn_v2.model";
  std::ofstream(v2) << "sgflow-ergcn 2" << text.substr(text.find('\n'));
  EXPECT_THROW(Model::load(v2), std::runtime_error);
  try {
    Model::load(v2);
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("version 2"), std::string::npos) << e.what();
  }
  const std::string wide = ::testing::TempDir() + "/ergcn_wide.model";
  std::string changed = text;
  changed.replace(changed.find("hidden 6"), 8, "hidden 7");
  std::ofstream(wide) << changed;
  try {
    Model::load(wide);
    ADD_FAILURE() << "a model whose matrices do not fit its configuration was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("where the configuration needs"), std::string::npos) << e.what();
  }
  const std::string junk = ::testing::TempDir() + "/ergcn_junk.model";
  std::ofstream(junk) << "hello\n";
  EXPECT_THROW(Model::load(junk), std::runtime_error);
  // A header asking for hidden 4096 and 64 bases (17 GiB of matrices, allocated before the numbers are
  // read) is refused before anything is allocated.
  const std::string huge = ::testing::TempDir() + "/ergcn_huge.model";
  std::ofstream(huge) << "sgflow-ergcn 1\nmlp 1\nhidden 4096\nsubgraphs 1\nl1 1\naugment 1\nbases 64\nlambda 0.8\nseed 1\nclasses 1 apple\n";
  try {
    Model::load(huge);
    ADD_FAILURE() << "a 17 GiB header was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("more than 16 M"), std::string::npos) << e.what();
  }
}

TEST(Ergcn, ThePairDistanceVariantIsSavedOnlyWhenOnAndNeedsThePreparedGraph) {
  const Graph g = small_graph();
  Config c;
  c.hidden = 6;
  const std::string paper = ::testing::TempDir() + "/ergcn_paper.model", with_d = ::testing::TempDir() + "/ergcn_d.model";
  Model(c, class_vocabulary({g})).save(paper);
  std::stringstream text;
  text << std::ifstream(paper).rdbuf();
  EXPECT_EQ(text.str().find("pair_distance"), std::string::npos) << "the paper's model file changed";
  EXPECT_FALSE(Model::load(paper).config().pair_distance);

  c.pair_distance = true;
  Model m(c, class_vocabulary({g}));
  m.parameters()["w_pair"] << -2.0, 0.5;
  m.parameters()["b_pair"] << 1.0;
  m.save(with_d);
  const Model back = Model::load(with_d);
  ASSERT_TRUE(back.config().pair_distance);
  const Prepared p = prepare(g, m.classes(), true);
  const Eigen::MatrixXd e = m.embed(p);
  ASSERT_FALSE(p.index_of_pair_s.empty());
  const int s = p.index_of_pair_s[0], o = p.index_of_pair_o[0];
  // D = e_s^T M e_o - 2 (d / 0.1) + 0.5 (d / 0.1)^2 + 1, worked out here from the positions.
  const double d = (g.nodes[static_cast<std::size_t>(s)].position - g.nodes[static_cast<std::size_t>(o)].position).norm() / 0.1;
  const double D = e.row(s).dot(m.parameters()["M"] * e.row(o).transpose()) - 2.0 * d + 0.5 * d * d + 1.0;
  EXPECT_NEAR(m.probability(e, s, o, &p), 1.0 / (1.0 + std::exp(-D)), 1e-12);
  EXPECT_NEAR(back.probabilities(back.embed(p), p.index_of_pair_s, p.index_of_pair_o, &p)[0], 1.0 / (1.0 + std::exp(-D)), 1e-12);
  EXPECT_THROW((void)m.probability(e, s, o), std::invalid_argument);
}

TEST(Ergcn, TheDatasetFormatRoundTripsAndNamesTheLineOfABadRecord) {
  const Graph g = small_graph();
  const std::string path = ::testing::TempDir() + "/ergcn_data.jsonl";
  {
    std::ofstream out(path);
    write_graph_line(out, g);
    write_graph_line(out, g);
  }
  const auto back = read_dataset(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].nodes.size(), g.nodes.size());
  EXPECT_EQ(back[1].edges.size(), g.edges.size());
  EXPECT_EQ(back[1].pairs.size(), g.pairs.size());
  EXPECT_EQ(back[1].nodes[3].truth, "red_block_1");
  {
    std::ofstream out(path, std::ios::app);
    out << R"({"nodes": [{"id": 1, "class": "a", "t_start": 0, "t_end": 1, "position": [0, 0]}], "edges": [], "pairs": []})" << "\n";
  }
  try {
    read_dataset(path);
    ADD_FAILURE() << "accepted a position with two values";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ergcn_data.jsonl:3:"), std::string::npos) << e.what();
  }
}

TEST(Ergcn, BadGraphsAreRefusedOrPassedThrough) {
  Graph g = small_graph();
  g.edges.push_back({1, 99, 0, 0.5, 1.0});
  EXPECT_THROW(prepare(g, {}, true), std::invalid_argument);
  Graph single;
  single.nodes = {node(1, "bowl", 0, 1, {0.5, 0, 0}, "bowl_1")};
  EXPECT_TRUE(candidate_pairs(single.nodes).empty());
  Config c;
  c.hidden = 4;
  Model m(c, {"bowl"});
  const Prepared p = prepare(single, m.classes(), true);
  EXPECT_EQ(m.embed(p).rows(), 1);
  EXPECT_EQ(m.loss(p, {}, {}, {}, nullptr), 0.0);
}

// ---- G* and the stage ----------------------------------------------------------------------------

namespace {

sgflow::msg::Track track(unsigned id, const std::string& cls, double t0, double t1, Eigen::Vector3d p, const std::string& truth) {
  sgflow::msg::Track t;
  t.id = id;
  t.class_name = cls;
  t.t_start = t0;
  t.t_end = t1;
  t.position = {p.x(), p.y(), p.z()};
  t.truth = truth;
  t.visible = true;
  return t;
}

sgflow::msg::Triplet triplet(const std::string& s, const std::string& r, const std::string& o, double c = 0.9) { return {s, r, o, c}; }

}  // namespace

TEST(Unify, MergesLinkedIdsRemapsAndDeduplicatesRelations) {
  sgflow::msg::Tracks last;
  last.tracks = {track(1, "red_block", 0.0, 1.5, {0.50, 0.00, 0.025}, ""), track(2, "bowl", 0.0, 4.0, {0.6, -0.2, 0.035}, ""),
                 track(4, "red_block", 2.0, 4.0, {0.52, 0.02, 0.025}, "")};
  std::vector<sgflow::msg::LocalSceneGraph> frames(3);
  frames[0].triplets = {triplet("red_block#1", "next_to", "bowl#2"), triplet("bowl#2", "next_to", "red_block#1")};
  frames[1].triplets = {triplet("red_block#4", "next_to", "bowl#2"), triplet("red_block#4", "on", "bowl#2", 0.3), triplet("ghost#9", "on", "bowl#2")};
  frames[2].triplets = {triplet("red_block#4", "next_to", "bowl#2", 0.7)};
  int unknown = 0;
  const Graph g = redundant_graph(last, frames, {0.5, 2.5, 3.5}, &unknown);
  EXPECT_EQ(unknown, 1);  // ghost#9 is not a track
  ASSERT_EQ(g.pairs.size(), 1u);
  const auto u = unify(g, {0.93}, 0.5);
  ASSERT_EQ(u.nodes.size(), 2u);
  EXPECT_EQ(u.nodes[0].name, "red_block_1");
  EXPECT_EQ(u.nodes[0].t_start, 0.0);
  EXPECT_EQ(u.nodes[0].t_end, 4.0);  // the union of both intervals
  EXPECT_NEAR(u.nodes[0].position.x, 0.51, 1e-12);  // the averaged positions
  EXPECT_EQ(u.nodes[1].name, "bowl_1");
  ASSERT_EQ(u.merges.size(), 2u);
  EXPECT_EQ(u.merges[0].track_ids, (std::vector<std::uint32_t>{1, 4}));
  EXPECT_NEAR(u.merges[0].confidence, 0.93, 1e-12);
  // red_block_1 -> bowl_1: next_to in 3 frames beats on in 1; bowl_1 -> red_block_1 next_to once.
  ASSERT_EQ(u.edges.size(), 2u);
  for (const auto& e : u.edges) {
    EXPECT_EQ(e.relation, "next_to");
    EXPECT_NE(e.subject, e.object);
  }
  // Below the threshold: nothing merges.
  EXPECT_EQ(unify(g, {0.2}, 0.5).nodes.size(), 3u);
}

// next_to excludes on, in and under between the same two objects, in either order (the relation
// definitions): the family seen in more frames wins for the pair. The votes of a misplaced-kiwi episode
// (realistic profile, dev seed): "in" in one frame, next_to from the microwave in two, from the kiwi in one.
TEST(Unify, NextToAndContainmentExcludeEachOtherPerPairByFrames) {
  sgflow::msg::Tracks last;
  last.tracks = {track(1, "microwave", 0.0, 4.0, {0.70, -0.19, 0.15}, ""), track(3, "kiwi", 0.0, 4.0, {0.50, -0.17, 0.04}, ""),
                 track(5, "bowl", 0.0, 4.0, {0.30, 0.20, 0.035}, ""), track(6, "apple", 0.0, 4.0, {0.30, 0.20, 0.04}, "")};
  std::vector<sgflow::msg::LocalSceneGraph> frames(4);
  frames[0].triplets = {triplet("kiwi#3", "in", "microwave#1", 0.68), triplet("apple#6", "in", "bowl#5", 0.8)};
  frames[1].triplets = {triplet("apple#6", "in", "bowl#5", 0.8)};
  frames[2].triplets = {triplet("microwave#1", "next_to", "kiwi#3", 0.53), triplet("apple#6", "next_to", "bowl#5", 0.6)};
  frames[3].triplets = {triplet("microwave#1", "next_to", "kiwi#3", 0.55), triplet("kiwi#3", "next_to", "microwave#1", 0.57)};
  const Graph g = redundant_graph(last, frames, {0.5, 1.0, 1.5, 2.0});
  const auto u = unify(g, std::vector<double>(g.pairs.size(), 0.0), 0.5);
  std::set<std::string> edges;
  for (const auto& e : u.edges) edges.insert(e.subject + " " + e.relation + " " + e.object);
  // Kiwi and microwave: next_to in frames 2 and 3 beats "in" in frame 0 (before: "in" won its ordered
  // pair on confidence, and G* held in and next_to at once). Apple and bowl: "in" in two frames beats
  // next_to in one.
  EXPECT_EQ(edges, (std::set<std::string>{"kiwi_1 next_to microwave_1", "microwave_1 next_to kiwi_1", "apple_1 in bowl_1"}));
  // One frame each, next_to with the larger summed confidence: next_to.
  frames = std::vector<sgflow::msg::LocalSceneGraph>(2);
  frames[0].triplets = {triplet("kiwi#3", "in", "microwave#1", 0.5)};
  frames[1].triplets = {triplet("microwave#1", "next_to", "kiwi#3", 0.6)};
  edges.clear();
  for (const auto& e : unify(redundant_graph(last, frames, {0.5, 1.0}), {}, 0.5).edges) edges.insert(e.subject + " " + e.relation + " " + e.object);
  EXPECT_EQ(edges, (std::set<std::string>{"microwave_1 next_to kiwi_1"}));
}

TEST(ErgcnStage, EmitsOneUnifiedSceneGraphPerSweepFromATrainedModel) {
  // Train a small model on synthetic sweeps, then run the stage over two sweeps of three views.
  const Model m = trained(synthetic(60, 7), 12, 80);
  const std::string model = ::testing::TempDir() + "/ergcn_stage.model";
  m.save(model);

  sgflow::testing::StageHarness h("type: ergcn.unify\nparams: {model: " + model + "}\n");
  for (std::uint32_t step = 0; step < 2; ++step) {
    for (std::uint32_t view = 0; view < 3; ++view) {
      sgflow::msg::RgbdFrame f;
      f.step = step;
      f.view = view;
      f.views = 3;
      f.stamp_ns = (step * 3 + view) * 1'000'000'000ULL;
      sgflow::msg::Tracks t;
      // Kiwi 1 is lost after view 0 and re-tracked as id 3 at nearly the same place.
      t.tracks = {track(1, "kiwi", 0.0, 0.5, {0.5, 0.1, 0.03}, ""), track(2, "kiwi", 0.0, 2.0, {0.5, -0.3, 0.03}, "")};
      if (view >= 1) t.tracks.push_back(track(3, "kiwi", 1.0, 2.0, {0.505, 0.102, 0.03}, ""));
      sgflow::msg::LocalSceneGraph g;
      h.feed("frames", f);
      h.feed("tracks", t);
      h.feed("graph", g);
    }
  }
  h.run();
  const auto out = h.values<sgflow::msg::UnifiedSceneGraph>("unified");
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].step, 1u);
  EXPECT_EQ(out[0].nodes.size(), 2u) << "the two ids of kiwi 1 were not merged";
  bool merged = false;
  for (const auto& me : out[0].merges) merged = merged || me.track_ids == std::vector<std::uint32_t>{1, 3};
  EXPECT_TRUE(merged);

  sgflow::testing::StageHarness missing("type: ergcn.unify\nparams: {model: /nonexistent/ergcn.model}\n");
  const auto& r = missing.run();
  EXPECT_EQ(r.outcome, sgflow::RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("/nonexistent/ergcn.model"), std::string::npos) << r.error;
}

// The closed loop's merge settings (issue 18, item 4): the distance rule merges the two ids of kiwi 1
// (2 mm apart) and not kiwi 2 (40 cm away), none merges nothing; the states of merged tracks are one
// node's attributes.
TEST(ErgcnStage, TheDistanceRuleAndNoMergeSettingsAndTheNodesStates) {
  const Model m = trained(synthetic(20, 3), 8, 10);
  const std::string model = ::testing::TempDir() + "/ergcn_rule.model";
  m.save(model);
  for (const std::string merge : {"distance", "none"}) {
    SCOPED_TRACE(merge);
    sgflow::testing::StageHarness h("type: ergcn.unify\nparams: {model: " + model + ", merge: " + merge + "}\n");
    for (std::uint32_t view = 0; view < 2; ++view) {
      sgflow::msg::RgbdFrame f;
      f.view = view;
      f.views = 2;
      f.stamp_ns = view * 1'000'000'000ULL;
      sgflow::msg::Tracks t;
      t.tracks = {track(1, "kiwi", 0.0, 0.5, {0.5, 0.1, 0.03}, ""), track(2, "kiwi", 0.0, 1.0, {0.5, -0.3, 0.03}, ""),
                  track(3, "kiwi", 1.0, 1.0, {0.502, 0.1, 0.03}, "")};
      t.tracks[2].attributes = {"open"};
      feed_view(h, f, t);
    }
    h.run();
    const auto out = h.values<sgflow::msg::UnifiedSceneGraph>("unified");
    ASSERT_EQ(out.size(), 1u);
    if (merge == "distance") {
      ASSERT_EQ(out[0].nodes.size(), 2u);
      EXPECT_EQ(out[0].nodes[0].attributes, std::vector<std::string>{"open"}) << "kiwi 1's node lost its merged track's state";
      EXPECT_TRUE(out[0].nodes[1].attributes.empty());
    } else {
      EXPECT_EQ(out[0].nodes.size(), 3u);
    }
  }
  sgflow::testing::StageHarness bad("type: ergcn.unify\nparams: {model: " + model + ", merge: rules}\n");
  try {
    (void)bad.run();
    ADD_FAILURE() << "merge: rules was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("must be one of ergcn, distance, none"), std::string::npos) << e.what();
  }
}

TEST(Unify, AChainOfLikelyPairsNeverFusesDistantObjects) {
  // Three red blocks in a row, 10 cm apart; every pair predicted "the same object".
  Graph g;
  for (unsigned i = 1; i <= 3; ++i) {
    Node n;
    n.id = i;
    n.class_name = "red_block";
    n.position = Eigen::Vector3d(0.1 * (i - 1), 0, 0);
    g.nodes.push_back(n);
  }
  g.pairs = {{1, 2, 0}, {2, 3, 0}, {1, 3, 0}};
  const std::vector<double> p = {0.9, 0.8, 0.7};
  EXPECT_EQ(unify(g, p, 0.5).nodes.size(), 1u);  // transitive closure: one node
  const auto guarded = unify(g, p, 0.5, 0.15);
  ASSERT_EQ(guarded.nodes.size(), 2u);            // 1-2 merged (the likelier pair), 3 kept apart from both
  EXPECT_EQ(guarded.merges.size(), 2u);
}

// Issue 18: the class-size guard. Two kiwis side by side in a bowl (10.5 cm apart, a likely pair) stay two
// nodes when kiwis may not merge beyond 1.3 x 7.5 cm, while the two pieces of one bowl, 11 cm apart,
// still merge under the bowl's 1.3 x 26 cm (capped by max_distance).
TEST(Unify, TheClassSizeGuardKeepsLookAlikesApartAndStillJoinsAContainersPieces) {
  Graph g;
  auto add = [&](unsigned id, const std::string& cls, double x) {
    Node n;
    n.id = id;
    n.class_name = cls;
    n.position = Eigen::Vector3d(x, 0, 0.03);
    g.nodes.push_back(n);
  };
  add(1, "kiwi", 0.50);
  add(2, "kiwi", 0.605);
  add(3, "bowl", 0.40);
  add(4, "bowl", 0.51);
  g.pairs = candidate_pairs(g.nodes);
  ASSERT_EQ(g.pairs.size(), 2u);
  const std::vector<double> p(g.pairs.size(), 0.9);
  EXPECT_EQ(unify(g, p, 0.5, 0.15).nodes.size(), 2u);  // without the guard: both pairs merged
  const auto guarded = unify(g, p, 0.5, 0.15, {{"kiwi", 1.3 * 0.075}, {"bowl", 1.3 * 0.26}});
  ASSERT_EQ(guarded.nodes.size(), 3u);
  std::set<std::vector<std::uint32_t>> groups;
  for (const auto& m : guarded.merges) groups.insert(m.track_ids);
  EXPECT_EQ(groups, (std::set<std::vector<std::uint32_t>>{{1}, {2}, {3, 4}}));
}

TEST(Unify, CatalogueSizesAreTheLargerHorizontalSideAndABadEntryNamesItsLine) {
  const std::string good = ::testing::TempDir() + "/sizes_good.yaml";
  std::ofstream(good) << "classes:\n  - {name: kiwi, size: [0.075, 0.060, 0.060]}\n  - {name: bowl, size: [0.20, 0.26, 0.07]}\n"
                         "  - {name: ghost}\n";
  const auto sizes = catalogue_sizes(good);
  EXPECT_EQ(sizes, (std::map<std::string, double>{{"kiwi", 0.075}, {"bowl", 0.26}}));
  auto message = [](const std::string& text) {
    const std::string path = ::testing::TempDir() + "/sizes_bad.yaml";
    std::ofstream(path) << text;
    try {
      (void)catalogue_sizes(path);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string dir = ::testing::TempDir();
  EXPECT_EQ(message("classes:\n  - {name: kiwi, size: [0.07, 0.06, 0.06]}\n  - {name: apple, size: [0.08, 0.08]}\n"),
            dir + "/sizes_bad.yaml:3: class 'apple': size is [X, Y, Z] in metres");
  EXPECT_EQ(message("classes:\n  - {name: apple, size: [0.08, -1, 0.07]}\n"), dir + "/sizes_bad.yaml:2: class 'apple': sizes must be positive metres");
  EXPECT_EQ(message("classes:\n  - {name: ghost}\n"), dir + "/sizes_bad.yaml:1: no class has a `size:`");
  EXPECT_EQ(message("kiwi: 1\n"), dir + "/sizes_bad.yaml:1: a palette file is a mapping with a `classes:` list");
  EXPECT_THROW((void)catalogue_sizes("/nonexistent/palette.yaml"), std::runtime_error);
}

// Through the stage: the distance rule at 0.2 m would merge two kiwis 10.5 cm apart; with the catalogue's
// sizes it does not. A sizes file that cannot be read fails the run naming it.
TEST(ErgcnStage, TheSizesParameterGuardsTheRulesMerges) {
  const Model m = trained(synthetic(20, 3), 8, 10);
  const std::string model = ::testing::TempDir() + "/ergcn_sizes.model";
  m.save(model);
  const std::string sizes = ::testing::TempDir() + "/ergcn_sizes.yaml";
  std::ofstream(sizes) << "classes:\n  - {name: kiwi, size: [0.075, 0.060, 0.060]}\n";
  for (const bool guarded : {false, true}) {
    SCOPED_TRACE(guarded);
    std::string params = "model: " + model + ", merge: distance, rule_distance: 0.2";
    if (guarded) params += ", sizes: " + sizes;
    sgflow::testing::StageHarness h("type: ergcn.unify\nparams: {" + params + "}\n");
    sgflow::msg::RgbdFrame f;
    f.views = 1;
    sgflow::msg::Tracks t;
    t.tracks = {track(1, "kiwi", 0.0, 1.0, {0.50, 0.1, 0.03}, ""), track(2, "kiwi", 0.0, 1.0, {0.605, 0.1, 0.03}, "")};
    feed_view(h, f, t);
    h.run();
    const auto out = h.values<sgflow::msg::UnifiedSceneGraph>("unified");
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].nodes.size(), guarded ? 2u : 1u);
  }
  sgflow::testing::StageHarness missing("type: ergcn.unify\nparams: {model: " + model + ", sizes: /nonexistent/sizes.yaml}\n");
  const auto& r = missing.run();
  EXPECT_EQ(r.outcome, sgflow::RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("/nonexistent/sizes.yaml"), std::string::npos) << r.error;
}

// Issue 21: inference runs over the links only (aggregate_sparse), decodes all pairs with one product and
// prepares sub-graphs by bisection. A random graph with shared interval end points, edges on span
// boundaries and self loops: the sub-graphs equal a brute-force construction, and the embeddings and
// probabilities equal the per-sub-graph loop that training runs (to 1e-9; the issue asks 1e-6).
TEST(ErgcnInference, TheFastPathEqualsTheReferenceLoop) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Graph g;
  g.source = "random";
  for (unsigned id = 1; id <= 300; ++id) {
    Node nd;
    nd.id = id;
    nd.class_name = "class_" + std::to_string(id % 5);
    nd.position = {u(rng), u(rng), 0.05 * u(rng)};
    nd.t_start = std::floor(20 * u(rng)) / 4;  // on a coarse grid: many shared end points
    nd.t_end = nd.t_start + std::floor(1 + 8 * u(rng)) / 4;
    nd.truth = "object_" + std::to_string(id / 2);
    g.nodes.push_back(nd);
  }
  for (int e = 0; e < 900; ++e) {
    const auto& a = g.nodes[static_cast<std::size_t>(u(rng) * 300) % 300];
    const auto& b = g.nodes[static_cast<std::size_t>(u(rng) * 300) % 300];
    const double t = e % 3 == 0 ? a.t_start : std::max(a.t_start, b.t_start) + 0.1 * u(rng);  // some exactly on a boundary
    g.edges.push_back({a.id, b.id, static_cast<int>(u(rng) * 4) % 4, t, 0.9});
  }
  g.pairs = candidate_pairs(g.nodes);
  const std::vector<Graph> train_set = synthetic(20, 3);
  Config c;
  c.hidden = 24;
  c.epochs = 5;
  Model m(c, class_vocabulary({g}));
  const Prepared p = prepare(g, m.classes(), true);

  // Brute force: span k = [t_k, t_k+1] of the sorted distinct end points; members cover it; an edge
  // belongs where its time lies in the span and both its nodes are members.
  std::set<double> points;
  for (const auto& nd : g.nodes) points.insert(nd.t_start), points.insert(nd.t_end);
  const std::vector<double> t(points.begin(), points.end());
  ASSERT_EQ(p.subs.size(), t.size() - 1);
  std::size_t links_total = 0;
  for (std::size_t k = 0; k + 1 < t.size(); ++k) {
    std::vector<int> members;
    for (int i = 0; i < 300; ++i) {
      if (g.nodes[static_cast<std::size_t>(i)].t_start <= t[k] && g.nodes[static_cast<std::size_t>(i)].t_end >= t[k + 1]) members.push_back(i);
    }
    ASSERT_EQ(p.subs[k].members, members) << "span " << k;
    std::set<std::tuple<int, int, int>> expected;
    for (const auto& e : g.edges) {
      const int a = static_cast<int>(e.subject) - 1, b = static_cast<int>(e.object) - 1;
      const bool in_a = std::binary_search(members.begin(), members.end(), a), in_b = std::binary_search(members.begin(), members.end(), b);
      if (e.t < t[k] || e.t > t[k + 1] || !in_a || !in_b || a == b) continue;
      expected.insert({e.relation, a, b});
      expected.insert({e.relation + kBaseRelations, b, a});
    }
    std::set<std::tuple<int, int, int>> got;
    for (std::size_t r = 0; r < p.subs[k].links.size(); ++r) {
      for (const auto& lk : p.subs[k].links[r]) got.insert({static_cast<int>(r), lk.i, lk.j});
    }
    ASSERT_EQ(got, expected) << "span " << k;
    links_total += got.size();
  }
  EXPECT_GT(links_total, 500u);

  const Eigen::MatrixXd fast = m.embed(p), reference = m.embed_reference(p);
  EXPECT_LT((fast - reference).cwiseAbs().maxCoeff(), 1e-9);
  const std::vector<double> batched = m.probabilities(fast, p.index_of_pair_s, p.index_of_pair_o);
  ASSERT_EQ(batched.size(), g.pairs.size());
  ASSERT_GT(batched.size(), 1000u);
  double worst = 0;
  for (std::size_t k = 0; k < batched.size(); ++k) {
    worst = std::max(worst, std::abs(batched[k] - m.probability(reference, p.index_of_pair_s[k], p.index_of_pair_o[k])));
  }
  EXPECT_LT(worst, 1e-9);
  // Prepared without the member lists (what the stage does): the same embeddings and probabilities; the
  // reference path, which needs the lists, refuses it.
  const Prepared light = prepare(g, m.classes(), true, /*members=*/false);
  EXPECT_FALSE(light.members);
  EXPECT_TRUE(light.member.empty());
  for (const auto& sub : light.subs) EXPECT_TRUE(sub.members.empty());
  const Eigen::MatrixXd from_light = m.embed(light);
  EXPECT_LT((from_light - reference).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(m.probabilities(from_light, light.index_of_pair_s, light.index_of_pair_o), batched);
  EXPECT_DOUBLE_EQ(m.flops(light), m.flops(p));
  EXPECT_THROW((void)m.embed_reference(light), std::logic_error);
  // The trained shipped model too (its weights make the ReLU of layer 1 cut).
  const Model shipped = Model::load(std::string(SGFLOW_SOURCE_DIR) + "/examples/models/ergcn.model");
  Graph sg = train_set[0];
  const Prepared sp = prepare(sg, shipped.classes(), shipped.config().subgraphs);
  EXPECT_LT((shipped.embed(sp) - shipped.embed_reference(sp)).cwiseAbs().maxCoeff(), 1e-9);
}

// Review finding: when every node is seen at one instant there is no interval, one sub-graph spans
// everything, and every edge belongs to it whatever its time (as before the bisection).
TEST(ErgcnInference, OneTimePointKeepsEveryEdge) {
  Graph g;
  g.source = "one instant";
  for (unsigned id = 1; id <= 4; ++id) {
    Node nd;
    nd.id = id;
    nd.class_name = "kiwi";
    nd.t_start = nd.t_end = 2.0;
    g.nodes.push_back(nd);
  }
  g.edges = {{1, 2, 0, 1.0, 1.0}, {2, 3, 1, 2.0, 1.0}, {3, 4, 2, 3.0, 1.0}};
  g.pairs = candidate_pairs(g.nodes);
  const Prepared p = prepare(g, {"kiwi"}, true);
  ASSERT_EQ(p.subs.size(), 1u);
  std::size_t links = 0;
  for (const auto& per_relation : p.subs[0].links) links += per_relation.size();
  EXPECT_EQ(links, 6u);  // three edges, each in both directions
}
