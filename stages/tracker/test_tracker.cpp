// The tracker family: the assignment solver, the MOT metrics on cases worked out by hand from
// TrackEval's definitions, OC-SORT's behaviour (occlusion re-update, class gating, crossing objects),
// and tracker.ocsort through the stage harness on a rendered tabletop sweep.
#include "assignment.hpp"
#include "mot_files.hpp"
#include "mot_metrics.hpp"
#include "ocsort.hpp"

#include "frame.hpp"
#include "to_msg.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include <unistd.h>

using namespace sgflow;
using namespace sgflow::tracker;

namespace {

const std::string kSource = SGFLOW_SOURCE_DIR;

msg::Detection det(double x, double y, double w, double h, const std::string& cls = "thing", double score = 0.9) {
  msg::Detection d;
  d.box = {x, y, w, h};
  d.class_name = cls;
  d.score = score;
  return d;
}

MotFrame frame_of(std::vector<MotBox> truth, std::vector<MotBox> tracks) { return MotFrame{std::move(truth), std::move(tracks)}; }

}  // namespace

TEST(Assignment, FindsTheMinimumCostMatchingOfRectangularMatrices) {
  // 3 x 3 with a unique optimum 1 + 2 + 2 = 5 (rows -> columns 1, 0, 2).
  const std::vector<double> c{4, 1, 3, 2, 0, 5, 3, 2, 2};
  EXPECT_EQ(vision::min_cost_assignment(c, 3, 3), (std::vector<int>{1, 0, 2}));
  // More rows than columns: one row is left out.
  const std::vector<double> tall{1, 9, 9, 1, 5, 5};
  EXPECT_EQ(vision::min_cost_assignment(tall, 3, 2), (std::vector<int>{0, 1, -1}));
  // A benefit below the threshold never displaces a good pair.
  const std::vector<double> b{0.9, 0.1, 0.8, 0.05};
  EXPECT_EQ(vision::max_benefit_matching(b, 2, 2, 0.3), (std::vector<int>{0, -1}));
  EXPECT_THROW(vision::min_cost_assignment({1, 2, 3}, 2, 2), std::invalid_argument);
}

TEST(MotMetrics, PerfectTrackingScoresOne) {
  std::vector<MotFrame> seq;
  for (int f = 0; f < 5; ++f) seq.push_back(frame_of({{1, {10.0 * f, 0, 20, 20}}, {2, {100, 50, 30, 30}}}, {{7, {10.0 * f, 0, 20, 20}}, {9, {100, 50, 30, 30}}}));
  const MotScores s = evaluate_mot(seq);
  EXPECT_DOUBLE_EQ(s.mota, 1.0);
  EXPECT_DOUBLE_EQ(s.idf1, 1.0);
  EXPECT_NEAR(s.hota, 1.0, 1e-12);
  EXPECT_NEAR(s.motp, 1.0, 1e-12);
  EXPECT_EQ(s.id_switches, 0);
}

TEST(Fragmentation, CountsObjectsWithTwoOrMoreIdsInASweep) {
  // Five frames of one sweep: apple_1 keeps id 3; apple_2 is lost after frame 2 and comes back as id 8;
  // block_1 is covered by ids 4 and 5 in the same frame (a split region); lemon_1 once by id 6; one
  // track covers no object. Two of four objects are fragmented.
  const std::vector<std::pair<std::string, std::uint32_t>> obs = {
      {"apple_1", 3}, {"apple_2", 7}, {"block_1", 4}, {"block_1", 5}, {"", 9},
      {"apple_1", 3}, {"apple_2", 7}, {"block_1", 4},
      {"apple_1", 3}, {"lemon_1", 6},
      {"apple_1", 3}, {"apple_2", 8}, {"block_1", 4},
      {"apple_1", 3}, {"apple_2", 8}, {"", 10}};
  const Fragmentation f = sweep_fragmentation(obs);
  EXPECT_EQ(f.objects, 4);
  EXPECT_EQ(f.fragmented, 2);
  EXPECT_DOUBLE_EQ(f.rate(), 0.5);
  // Sweeps add up object by object; an empty sweep counts nothing and its rate is 0.
  Fragmentation total = sweep_fragmentation({});
  EXPECT_EQ(total.objects, 0);
  EXPECT_DOUBLE_EQ(total.rate(), 0.0);
  total += f;
  total += sweep_fragmentation({{"apple_1", 1}, {"apple_1", 1}});
  EXPECT_EQ(total.objects, 5);
  EXPECT_EQ(total.fragmented, 2);
  EXPECT_DOUBLE_EQ(total.rate(), 0.4);
}

TEST(MotMetrics, AMissedFrameHalvesDetectionAndAssociation) {
  // Ground truth in two frames, the tracker in the first only: DetA = 1/2; the one TP's id pair has
  // association IoU 1 / (2 + 1 - 1) = 1/2; HOTA = 1/2 at every alpha; LocA = 1; MOTA = 1/2.
  const MotScores s = evaluate_mot({frame_of({{1, {0, 0, 10, 10}}}, {{1, {0, 0, 10, 10}}}), frame_of({{1, {0, 0, 10, 10}}}, {})});
  EXPECT_NEAR(s.deta, 0.5, 1e-12);
  EXPECT_NEAR(s.assa, 0.5, 1e-12);
  EXPECT_NEAR(s.hota, 0.5, 1e-12);
  EXPECT_NEAR(s.loca, 1.0, 1e-12);
  EXPECT_NEAR(s.mota, 0.5, 1e-12);
  EXPECT_NEAR(s.idf1, 2.0 / 3.0, 1e-12);  // IDTP 1, IDFN 1, IDFP 0
}

TEST(MotMetrics, AnIdSwitchCostsMotaOnceAndIdentityHalf) {
  // One object over four frames; the tracker calls it 1 twice, then 2 twice.
  std::vector<MotFrame> seq;
  for (int f = 0; f < 4; ++f) seq.push_back(frame_of({{1, {0, 0, 10, 10}}}, {{f < 2 ? 1 : 2, {0, 0, 10, 10}}}));
  const MotScores s = evaluate_mot(seq);
  EXPECT_EQ(s.id_switches, 1);
  EXPECT_NEAR(s.mota, 0.75, 1e-12);          // (4 - 0 - 1) / 4
  EXPECT_NEAR(s.idf1, 0.5, 1e-12);           // IDTP 2, IDFP 2, IDFN 2
  EXPECT_NEAR(s.deta, 1.0, 1e-12);
  EXPECT_NEAR(s.assa, 0.5, 1e-12);           // each pair: 2 / (4 + 2 - 2)
  EXPECT_NEAR(s.hota, std::sqrt(0.5), 1e-12);
}

TEST(MotMetrics, LocalisationThresholdsShapeHota) {
  // A box shifted to IoU 0.6 counts at alpha <= 0.6 only: 12 of 19 thresholds, HOTA = 12/19. LocA is 0.6
  // where it counts and, as in TrackEval (eps / eps), 1 at thresholds without any match.
  const msg::Box2 g{0, 0, 100, 100};
  const double shift = 100.0 - 2 * 100.0 * 0.6 / (1 + 0.6);  // IoU of two 100x100 boxes offset horizontally = 0.6
  const MotScores s = evaluate_mot({frame_of({{1, g}}, {{1, {shift, 0, 100, 100}}})});
  EXPECT_NEAR(s.hota, 12.0 / 19.0, 1e-9);
  EXPECT_NEAR(s.loca, (12 * 0.6 + 7 * 1.0) / 19.0, 1e-9);
  EXPECT_NEAR(s.mota, 1.0, 1e-12);  // CLEAR counts it at IoU >= 0.5
}

TEST(OcSort, KeepsTheIdAcrossAnOcclusionAndReupdatesTheVelocity) {
  OcSortOptions o;
  o.appearance_weight = 0;
  OcSort t(o);
  unsigned id = 0;
  for (int f = 0; f < 20; ++f) {
    std::vector<msg::Detection> d;
    if (f < 8 || f >= 12) d.push_back(det(10.0 + 6.0 * f, 40, 30, 30));  // occluded in frames 8..11
    const auto tracks = t.update(d, {}, nullptr, f * 0.05);
    ASSERT_EQ(tracks.size(), 1u) << "frame " << f;
    if (f == 0) id = tracks[0].id;
    EXPECT_EQ(tracks[0].id, id) << "frame " << f;
    EXPECT_EQ(tracks[0].visible, f < 8 || f >= 12);
  }
}

TEST(OcSort, NeverAssociatesAcrossClassesWhenGated) {
  OcSort t;
  (void)t.update({det(10, 10, 40, 40, "red_block")}, {}, nullptr, 0.0);
  const auto tracks = t.update({det(11, 10, 40, 40, "blue_block")}, {}, nullptr, 0.1);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_NE(tracks[0].class_name, tracks[1].class_name);
}

// One object taken for another class in one view (a lemon seen as a yellow block at the image's edge)
// keeps one track, whose class is the one of most summed score; a different object of another class at
// another place still gets its own track.
TEST(OcSort, AnObjectSeenAsAnotherClassInOneViewKeepsOneTrack) {
  auto at = [](msg::Detection d, double x, double y, double z) {
    d.has_position = true;
    d.position_in_base = {x, y, z};
    return d;
  };
  OcSortOptions on;
  on.relabel_distance = 0.03;
  OcSort t(on);
  (void)t.update({at(det(10, 10, 40, 40, "yellow_block", 0.5), 0.5, 0.3, 0.03)}, {}, nullptr, 0.0);
  (void)t.update({at(det(11, 10, 40, 40, "lemon", 0.7), 0.51, 0.3, 0.03), at(det(200, 10, 40, 40, "red_block"), 0.9, 0.3, 0.03)}, {}, nullptr, 0.1);
  const auto tracks = t.update({at(det(12, 10, 40, 40, "lemon", 0.8), 0.5, 0.31, 0.03)}, {}, nullptr, 0.2);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].class_name, "lemon");
  EXPECT_EQ(tracks[0].observations, 3u);
  EXPECT_EQ(tracks[1].class_name, "red_block");
  // Off (the default), each class keeps its own track.
  OcSort u;
  (void)u.update({at(det(10, 10, 40, 40, "yellow_block", 0.5), 0.5, 0.3, 0.03)}, {}, nullptr, 0.0);
  EXPECT_EQ(u.update({at(det(11, 10, 40, 40, "lemon", 0.7), 0.51, 0.3, 0.03)}, {}, nullptr, 0.1).size(), 2u);
}

TEST(OcSort, FollowsTwoObjectsThatCross) {
  OcSortOptions o;
  o.appearance_weight = 0;
  OcSort t(o);
  std::map<unsigned, std::vector<double>> xs;
  for (int f = 0; f <= 20; ++f) {
    // A moves right, B moves left, at different heights so their boxes overlap only partly.
    const auto tracks = t.update({det(10.0 + 8.0 * f, 40, 30, 30), det(170.0 - 8.0 * f, 52, 30, 30)}, {}, nullptr, f * 0.05);
    for (const auto& tr : tracks) xs[tr.id].push_back(tr.box.x);
  }
  ASSERT_EQ(xs.size(), 2u);
  for (const auto& [id, x] : xs) {
    ASSERT_EQ(x.size(), 21u);
    const bool rightwards = x.back() > x.front();
    for (std::size_t k = 1; k < x.size(); ++k) EXPECT_EQ(x[k] > x[k - 1], rightwards) << "track " << id << " turned at frame " << k;
  }
}

TEST(TrackerStage, TracksASweepWithThreeDimensionalPositionsAndTheFeatureVector) {
  tabletop::WorldOptions wo;
  wo.width = 320;
  wo.height = 240;
  wo.views = 8;
  tabletop::TabletopWorld world(tabletop::load_scene(kSource + "/examples/scenes/tabletop/task1_stack.yaml"), wo);
  // The detections come from the detector stage itself, through its own harness.
  sgflow::testing::StageHarness detect("type: detector.segment\nparams: {palette: " + kSource + "/examples/models/tabletop_palette.yaml}\n");
  sgflow::testing::StageHarness h("type: tracker.ocsort\n");
  const auto views = world.capture();
  std::vector<msg::RgbdFrame> frames;
  for (std::size_t i = 0; i < views.size(); ++i) {
    msg::RgbdFrame f = tabletop::to_frame(views[i], world.objects(), 0, static_cast<int>(i), static_cast<int>(views.size()), true);
    f.stamp_ns = static_cast<std::uint64_t>(i) * 500'000'000ULL;
    detect.feed("frames", f);
    frames.push_back(std::move(f));
  }
  detect.run();
  const auto detections = detect.values<msg::Detections>("detections");
  ASSERT_EQ(detections.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    h.feed("frames", frames[i]);
    h.feed("detections", detections[i]);
  }
  h.run();
  const auto out = h.values<msg::Tracks>("tracks");
  ASSERT_EQ(out.size(), views.size());
  const auto& last = out.back().tracks;
  std::set<std::string> covered;
  for (const auto& t : last) {
    ASSERT_FALSE(t.truth.empty()) << "track " << t.id;
    covered.insert(t.truth);
    const auto& truth = [&]() -> const tabletop::Object& {
      for (const auto& o : world.objects()) {
        if (o.name == t.truth) return o;
      }
      throw std::runtime_error("no object " + t.truth);
    }();
    EXPECT_EQ(t.class_name, truth.label);
    const Eigen::Vector3d centre = truth.position + Eigen::Vector3d(0, 0, truth.size.z() / 2);
    EXPECT_LT((vision::to_eigen(t.position) - centre).norm(), 0.04) << t.truth;
    EXPECT_LE(t.t_start, t.t_end);
    EXPECT_GE(t.observations, 1u);
  }
  EXPECT_EQ(covered.size(), 4u);  // every object of the scene (a bowl and three blocks) has a track
  // Duplicates are allowed (E-RGCN merges them) but most objects keep one id across the sweep.
  EXPECT_LE(last.size(), 8u);
}

// A new sweep starts the tracker afresh, ids included: E-RGCN's node feature reads the id over the
// sweep's largest id, and its training data (one tracker per sweep) numbered every sweep from 1.
TEST(TrackerStage, ANewSweepRestartsTheIdsAsANewTrackerWould) {
  sgflow::testing::StageHarness h("type: tracker.ocsort\nparams: {appearance_weight: 0}\n");
  for (std::uint32_t step = 0; step < 2; ++step) {
    for (int view = 0; view < 3; ++view) {
      msg::RgbdFrame f;
      f.step = step;
      f.view = static_cast<std::uint32_t>(view);
      f.stamp_ns = static_cast<std::uint64_t>(step * 3 + static_cast<std::uint32_t>(view)) * 500'000'000ULL;
      msg::Detections d;
      d.view = f.view;
      d.stamp_ns = f.stamp_ns;
      d.detections = {det(10 + 5.0 * view, 10, 30, 30, "a"), det(100, 80, 30, 30, "b")};
      h.feed("frames", f);
      h.feed("detections", d);
    }
  }
  h.run();
  const auto out = h.values<msg::Tracks>("tracks");
  ASSERT_EQ(out.size(), 6u);
  for (const std::size_t last_of_sweep : {std::size_t{2}, std::size_t{5}}) {
    std::set<unsigned> ids;
    for (const auto& t : out[last_of_sweep].tracks) ids.insert(t.id);
    EXPECT_EQ(ids, (std::set<unsigned>{1, 2})) << "sweep ending at frame " << last_of_sweep;
  }
}

// sgflow eval mot's reader and scorer on folders the test writes, against figures worked by hand.
namespace {
std::filesystem::path mot_dir(const std::string& name) {
  const auto p = std::filesystem::path(sgflow::testing::scratch_dir("mot")) / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}
void write_text(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
}
}  // namespace

TEST(MotFiles, OneIdentitySwitchGivesTheFiguresWorkedByHand) {
  const auto gt = mot_dir("switch_gt"), res = mot_dir("switch_res");
  // One person standing still for four frames; the tracker follows it perfectly but changes its id
  // after frame 2.
  write_text(gt / "seq" / "gt" / "gt.txt", "1,1,10,10,40,80,1,1,1\n2,1,10,10,40,80,1,1,1\n3,1,10,10,40,80,1,1,1\n4,1,10,10,40,80,1,1,1\n");
  write_text(gt / "seq" / "seqinfo.ini", "[Sequence]\nname=seq\nseqLength=4\n");
  write_text(res / "seq.txt", "1,1,10,10,40,80,1,-1,-1,-1\n2,1,10,10,40,80,1,-1,-1,-1\n3,2,10,10,40,80,1,-1,-1,-1\n4,2,10,10,40,80,1,-1,-1,-1\n");
  const auto e = evaluate_mot_folders(gt.string(), res.string(), MotPreprocessing::kPlain);
  ASSERT_EQ(e.sequences.size(), 1u);
  const MotScores& s = e.sequences[0].scores;
  EXPECT_EQ(e.sequences[0].length, 4);
  EXPECT_EQ(s.tp, 4);
  EXPECT_EQ(s.fp, 0);
  EXPECT_EQ(s.fn, 0);
  EXPECT_EQ(s.id_switches, 1);
  EXPECT_DOUBLE_EQ(s.mota, 0.75);       // (4 - 0 - 1) / 4
  EXPECT_DOUBLE_EQ(s.motp, 1.0);
  EXPECT_DOUBLE_EQ(s.idf1, 0.5);        // IDTP 2, IDFP 2, IDFN 2: 2*2 / (2*2 + 2 + 2)
  EXPECT_NEAR(s.deta, 1.0, 1e-12);      // every box matched at every alpha (IoU 1)
  EXPECT_NEAR(s.assa, 0.5, 1e-12);      // each TP's pair: TPA 2, FNA 2, FPA 0
  EXPECT_NEAR(s.hota, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(s.loca, 1.0, 1e-12);
  // Against itself: everything perfect.
  write_text(res / "seq.txt", "1,1,10,10,40,80,1\n2,1,10,10,40,80,1\n3,1,10,10,40,80,1\n4,1,10,10,40,80,1\n");
  const auto same = evaluate_mot_folders(gt.string(), res.string(), MotPreprocessing::kPlain);
  EXPECT_NEAR(same.combined.hota, 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(same.combined.idf1, 1.0);
}

TEST(MotFiles, Mot17PreprocessingScoresPedestriansAndDropsPredictionsOnDistractors) {
  const auto gt = mot_dir("mot17_gt"), res = mot_dir("mot17_res");
  // A pedestrian (class 1) in frames 1-2, a distractor (class 8) in frame 1, a static person (class 7)
  // in frame 2 and a zero-marked pedestrian row (ignored everywhere); the tracker covers the pedestrian
  // and, in frame 1, the distractor.
  write_text(gt / "s" / "gt" / "gt.txt",
             "1,1,10,10,40,80,1,1,1\n2,1,12,10,40,80,1,1,1\n1,5,200,10,40,80,1,8,1\n2,6,400,10,40,80,1,7,1\n2,7,600,10,40,80,0,1,1\n"
             "3,1,14,10,40,80,1,1,1\n3,8,300,10,40,80,0,8,1\n");  // frame 3: a zero-marked distractor, as MOT17's files mark them
  write_text(res / "data" / "s.txt", "1,1,10,10,40,80,0.9\n2,1,12,10,40,80,0.8\n1,9,200,10,40,80,0.7\n3,1,14,10,40,80,0.9\n3,9,300,10,40,80,0.6\n");
  const auto mot17 = evaluate_mot_folders(gt.string(), res.string(), MotPreprocessing::kMot17).sequences.at(0).scores;
  EXPECT_EQ(mot17.truth, 3);
  EXPECT_EQ(mot17.tp, 3);
  EXPECT_EQ(mot17.fp, 0);  // the predictions on the distractors (zero-marked or not) are removed, not counted
  EXPECT_EQ(mot17.fn, 0);  // the static person is not a target
  EXPECT_DOUBLE_EQ(mot17.mota, 1.0);
  const auto plain = evaluate_mot_folders(gt.string(), res.string(), MotPreprocessing::kPlain).sequences.at(0).scores;
  EXPECT_EQ(plain.truth, 5);  // every row with conf != 0
  EXPECT_EQ(plain.tp, 4);
  EXPECT_EQ(plain.fn, 1);
  EXPECT_EQ(plain.fp, 1);     // the prediction on the zero-marked distractor
  EXPECT_DOUBLE_EQ(plain.mota, 0.6);  // (4 - 1 - 0) / 5
}

TEST(MotFiles, MissingOrMalformedFilesAreErrorsNamingTheFile) {
  const auto gt = mot_dir("bad_gt"), res = mot_dir("bad_res");
  write_text(gt / "a" / "gt" / "gt.txt", "1,1,10,10,40,80,1,1,1\n");
  write_text(gt / "a" / "seqinfo.ini", "[Sequence]\nseqLength=2\n");
  auto message = [&] {
    try {
      evaluate_mot_folders(gt.string(), res.string(), MotPreprocessing::kPlain);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message().find("no result file for sequence a"), std::string::npos) << message();
  write_text(res / "a.txt", "1,1,10,10\n");
  EXPECT_NE(message().find("a.txt:1: expected frame,id,x,y,w,h"), std::string::npos) << message();
  write_text(res / "a.txt", "3,1,10,10,40,80,1\n");
  EXPECT_NE(message().find("past the sequence's 2 frames"), std::string::npos) << message();
  write_text(res / "a.txt", "3000000000,1,10,10,40,80,1\n");  // no int holds it: refused, never cast
  EXPECT_NE(message().find("a.txt:1: the frame number is not a whole number in [1, 10000000]"), std::string::npos) << message();
  write_text(res / "a.txt", "1,1,10,10,40,80,1\n");
  write_text(gt / "a" / "gt" / "gt.txt", "5,1,10,10,40,80,1,1,1\n");  // ground truth past seqLength
  EXPECT_NE(message().find("gt.txt: frame 5 is past the sequence's 2 frames"), std::string::npos) << message();
  write_text(gt / "a" / "seqinfo.ini", "[Sequence]\nseqLength=-5\n");
  EXPECT_NE(message().find("seqLength -5 is not in [1, 10000000]"), std::string::npos) << message();
  std::filesystem::remove_all(gt / "a");
  EXPECT_NE(message().find("no sequence"), std::string::npos) << message();
}

// Combined figures keep every sequence's identities apart, whatever ids the files use.
TEST(MotFiles, CombinedIdsNeverCollideAcrossSequences) {
  const auto gt = mot_dir("ids_gt"), res = mot_dir("ids_res");
  // Sequence a's id 1000001 and sequence b's id 1 would meet under an offset of 10^6 per sequence.
  write_text(gt / "a" / "gt" / "gt.txt", "1,1000001,10,10,40,80,1,1,1\n2,1000001,10,10,40,80,1,1,1\n");
  write_text(gt / "b" / "gt" / "gt.txt", "1,1,10,10,40,80,1,1,1\n2,1,10,10,40,80,1,1,1\n");
  // Both tracks are id 7: an offset would give the two people one ground-truth id followed by two
  // tracker ids (an identity switch, IDF1 0.5); renumbering keeps four identities apart.
  write_text(res / "a.txt", "1,7,10,10,40,80,1\n2,7,10,10,40,80,1\n");
  write_text(res / "b.txt", "1,7,10,10,40,80,1\n2,7,10,10,40,80,1\n");
  const auto e = evaluate_mot_folders(gt.string(), res.string(), MotPreprocessing::kPlain);
  EXPECT_DOUBLE_EQ(e.combined.idf1, 1.0);
  EXPECT_NEAR(e.combined.hota, 1.0, 1e-12);
  EXPECT_EQ(e.combined.id_switches, 0);
}

// Public detections: seqinfo.ini and det/det.txt read strictly, errors naming file:line.
TEST(MotFiles, PublicDetectionsAndSeqinfoAreReadStrictly) {
  const auto d = mot_dir("public");
  write_text(d / "s" / "seqinfo.ini", "[Sequence]\nname=s\nframeRate=25\nseqLength=3\nimWidth=64\nimHeight=48\n");
  write_text(d / "s" / "det" / "det.txt", "1,-1,1,2,3,4,0.9,-1,-1,-1\n3,-1,5,6,7,8,0.3\n\n3,-1,9,9,9,9,0.6\n");
  const auto info = read_seqinfo((d / "s").string());
  EXPECT_EQ(info.length, 3);
  EXPECT_EQ(info.width, 64);
  EXPECT_EQ(info.height, 48);
  EXPECT_DOUBLE_EQ(info.frame_rate, 25);
  EXPECT_EQ(info.image_dir, "img1");
  const std::string det_file = (d / "s" / "det" / "det.txt").string();
  const auto all = read_mot_detections(det_file, 3, std::numeric_limits<double>::lowest());
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].size(), 1u);
  EXPECT_EQ(all[1].size(), 0u);  // frame 2 has none
  EXPECT_EQ(all[2].size(), 2u);
  EXPECT_DOUBLE_EQ(all[0][0].box.height, 4);
  EXPECT_EQ(read_mot_detections(det_file, 3, 0.5)[2].size(), 1u);  // conf 0.3 dropped
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([&] { read_mot_detections(det_file, 2, 0); }), det_file + ":2: frame 3 is not a whole number in [1, 2] (seqLength)");
  write_text(d / "s" / "det" / "det.txt", "1,-1,1,2,3,4,0.9\n1,-1,1,2,x\n");
  EXPECT_EQ(message([&] { read_mot_detections(det_file, 3, 0); }), det_file + ":2: expected frame,id,x,y,w,h,conf,...");
  write_text(d / "s" / "det" / "det.txt", "1,-1,1,2,0,4,0.9\n");
  EXPECT_EQ(message([&] { read_mot_detections(det_file, 3, 0); }), det_file + ":1: a box without area (width and height must be positive)");
  const std::string ini = (d / "s" / "seqinfo.ini").string();
  write_text(d / "s" / "seqinfo.ini", "[Sequence]\nseqLength=3\nimWidth=64\nimHeight=-48\nframeRate=25\n");
  EXPECT_EQ(message([&] { read_seqinfo((d / "s").string()); }), ini + ":4: imHeight '-48' is not a positive number (at most 100000)");
  write_text(d / "s" / "seqinfo.ini", "[Sequence]\nseqLength=3\nimWidth=64\nimHeight=48\n");
  EXPECT_EQ(message([&] { read_seqinfo((d / "s").string()); }), ini + ": no frameRate= line");
  write_text(d / "s" / "seqinfo.ini", "[Sequence]\nseqLength 3\n");
  EXPECT_EQ(message([&] { read_seqinfo((d / "s").string()); }), ini + ":2: expected key=value");
}

// tracker.mot_detections through the harness: one frame and one detection list per frame 1..seqLength,
// view = frame - 1, stamps from frameRate, min_conf applied.
TEST(MotDetectionsStage, EmitsEveryFrameOfTheSequence) {
  const auto d = mot_dir("stage");
  write_text(d / "seq" / "seqinfo.ini", "[Sequence]\nframeRate=10\nseqLength=4\nimWidth=64\nimHeight=48\n");
  write_text(d / "seq" / "det" / "det.txt", "1,-1,1,2,3,4,0.9\n3,-1,5,6,7,8,0.2\n3,-1,5,6,7,8,0.8\n");
  sgflow::testing::StageHarness h("type: tracker.mot_detections\nparams: {sequence: '" + (d / "seq").string() + "', min_conf: 0.5}\n");
  h.run();
  const auto frames = h.values<msg::RgbdFrame>("frames");
  const auto dets = h.values<msg::Detections>("detections");
  ASSERT_EQ(frames.size(), 4u);
  ASSERT_EQ(dets.size(), 4u);
  EXPECT_EQ(frames[2].view, 2u);
  EXPECT_EQ(frames[2].views, 4u);
  EXPECT_EQ(frames[2].stamp_ns, 200'000'000u);
  EXPECT_EQ(frames[0].intrinsics.width, 64u);
  EXPECT_TRUE(frames[0].rgb.empty());  // no img1/
  EXPECT_EQ(dets[0].detections.size(), 1u);
  EXPECT_EQ(dets[1].detections.size(), 0u);
  ASSERT_EQ(dets[2].detections.size(), 1u);
  EXPECT_DOUBLE_EQ(dets[2].detections[0].score, 0.8);
  // A malformed file fails the run, naming file:line.
  write_text(d / "seq" / "det" / "det.txt", "1,-1,1,2,3,4,0.9\n2,-1,oops\n");
  sgflow::testing::StageHarness bad("type: tracker.mot_detections\nparams: {sequence: '" + (d / "seq").string() + "'}\n");
  const auto& r = bad.run();
  EXPECT_NE(r.outcome, sgflow::RunResult::Outcome::kCompleted);
  EXPECT_NE(r.error.find("det.txt:2: expected frame,id,x,y,w,h"), std::string::npos) << r.error;
}

// With imDir present, each frame carries its image as RGB8; an image of another size than seqinfo.ini's
// fails the run naming the file.
TEST(MotDetectionsStage, CarriesTheSequencesImages) {
  const auto d = mot_dir("images");
  write_text(d / "seq" / "seqinfo.ini", "[Sequence]\nimDir=img1\nimExt=.png\nframeRate=10\nseqLength=2\nimWidth=64\nimHeight=48\n");
  write_text(d / "seq" / "det" / "det.txt", "1,-1,1,2,3,4,0.9\n2,-1,1,2,3,4,0.9\n");
  std::filesystem::create_directories(d / "seq" / "img1");
  const cv::Mat image(48, 64, CV_8UC3, cv::Scalar(30, 10, 200));  // BGR: red 200, green 10, blue 30
  ASSERT_TRUE(cv::imwrite((d / "seq" / "img1" / "000001.png").string(), image));
  ASSERT_TRUE(cv::imwrite((d / "seq" / "img1" / "000002.png").string(), image));
  const std::string stage = "type: tracker.mot_detections\nparams: {sequence: '" + (d / "seq").string() + "'}\n";
  sgflow::testing::StageHarness h(stage);
  ASSERT_EQ(h.run().outcome, sgflow::RunResult::Outcome::kCompleted) << h.result().error;
  const auto frames = h.values<msg::RgbdFrame>("frames");
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_EQ(frames[1].rgb.size(), 64u * 48u * 3u);
  EXPECT_EQ(frames[1].rgb[0], 200);
  EXPECT_EQ(frames[1].rgb[1], 10);
  EXPECT_EQ(frames[1].rgb[2], 30);
  EXPECT_EQ(vision::check_frame(frames[1], false), "");  // usable by tracker.ocsort's appearance cue
  ASSERT_TRUE(cv::imwrite((d / "seq" / "img1" / "000002.png").string(), cv::Mat(40, 64, CV_8UC3, cv::Scalar(0, 0, 0))));
  sgflow::testing::StageHarness bad(stage);
  const auto& r = bad.run();
  EXPECT_NE(r.outcome, sgflow::RunResult::Outcome::kCompleted);
  EXPECT_NE(r.error.find("000002.png: 64x40 pixels, seqinfo.ini says 64x48"), std::string::npos) << r.error;
}
