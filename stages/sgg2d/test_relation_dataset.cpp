// Relation datasets (relation_dataset.hpp): the JSON reader, the predicate mapping and the per-relation
// scores, on a hand-made set of three images whose geometric verdicts follow from the rules in
// relations.cpp (worked out below); bad input with the exact messages.
#include "relation_dataset.hpp"

#include "testing/onnx_builder.hpp"

#include <gtest/gtest.h>

#include <functional>

using namespace sgflow;
using namespace sgflow::sgg2d;

namespace {

// Three images. Sizes and positions are multiples of 1/64 m, so every feature the rules read is exact.
//
// stack: red, blue, green blocks of 0.0625 m and a lemon, on a table at z = 0.
//   red x [.46875, .53125] y [-.03125, .03125] z [0, .0625]; blue the same at z [.0625, .125];
//   green y [.09375, .15625] z [0, .0625]; the lemon 0.375 m and 0.5 m away in x and y.
//   geometric: blue on red (bottom 0 above red's top, centre within red's footprint); red under blue
//   (blue's bottom 0 above red's top, footprints overlap); green next_to red and red next_to green
//   (footprint gap 0.0625 <= 0.10, heights overlap); blue-green none (blue's bottom at green's top:
//   not next_to; blue's centre 0.09375 outside green's footprint: not on); green-blue none; the lemon
//   none with everything (gaps > 0.3).
//   annotated: blue "on top of" red, red "below" blue, green "beside" red, lemon "left of" red (ignored).
// bowl: a bowl x [.375, .625] y [-.125, .125] z [0, .0625], a kiwi of 0.0625 m at z [.015625, .078125]
//   in its middle, an apple of 0.0625 m at y [.21875, .28125].
//   geometric: kiwi in bowl (centre inside, bottom .046875 below the rim, above the bowl's bottom);
//   bowl next_to kiwi (not in: the bowl's bottom is below the kiwi's; footprints overlap, heights
//   overlap); apple next_to bowl and bowl next_to apple (gap .09375); apple-kiwi none (gap .1875).
//   annotated: kiwi "inside" bowl and kiwi "on top of" bowl (a pair with two relations), apple
//   "beside" bowl, bowl "beside" apple.
// photo: a cup and a table, boxes only: every 3D feature is zero, and zero extents touch at zero height,
//   so geometric says on for both pairs. annotated: cup "on top of" table.
const char* kData = R"({"images": [
 {"id": "stack", "width": 640, "height": 480, "objects": [
   {"id": 1, "class": "red_block", "box": [297.7, 338.2, 44.6, 44.6], "centroid": [0.5, 0, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 2, "class": "blue_block", "box": [297.7, 293.6, 44.6, 44.6], "centroid": [0.5, 0, 0.09375], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 3, "class": "green_block", "box": [208.4, 338.2, 44.6, 44.6], "centroid": [0.5, 0.125, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 4, "class": "lemon", "box": [538.0, 304.0, 29.1, 29.1], "centroid": [0.875, -0.5, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 1.075}],
  "relations": [{"subject": 2, "predicate": "on top of", "object": 1}, {"subject": 1, "predicate": "below", "object": 2},
                {"subject": 3, "predicate": "beside", "object": 1}, {"subject": 4, "predicate": "left of", "object": 1}]},
 {"id": "bowl", "width": 640, "height": 480, "objects": [
   {"id": 10, "class": "bowl", "box": [230.7, 338.2, 178.6, 44.6], "centroid": [0.5, 0, 0.03125], "extent": [0.25, 0.25, 0.0625], "depth": 0.7},
   {"id": 11, "class": "kiwi", "box": [297.7, 327.1, 44.6, 44.6], "centroid": [0.5, 0, 0.046875], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 12, "class": "apple", "box": [119.1, 338.2, 44.6, 44.6], "centroid": [0.5, 0.25, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7}],
  "relations": [{"subject": 11, "predicate": "inside", "object": 10}, {"subject": 11, "predicate": "on top of", "object": 10},
                {"subject": 12, "predicate": "beside", "object": 10}, {"subject": 10, "predicate": "beside", "object": 12}]},
 {"id": "photo", "objects": [
   {"id": 1, "class": "cup", "box": [140, 100, 40, 50]},
   {"id": 2, "class": "table", "box": [40, 150, 400, 200]}],
  "relations": [{"subject": 1, "predicate": "on top of", "object": 2}]}]})";

const char* kMapping = "# the hand-made set's predicates\non top of: on\nbelow: under\nbeside: next_to\ninside: in\nleft of: ignore\n";

const std::size_t kOn = 1, kNextTo = 2, kIn = 3, kUnder = 4;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

void expect_score(const RelationScore& s, long support, long predicted, long tp, double precision, double recall, double f1, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(s.support, support);
  EXPECT_EQ(s.predicted, predicted);
  EXPECT_EQ(s.tp, tp);
  ASSERT_TRUE(s.precision && s.recall && s.f1);
  EXPECT_NEAR(*s.precision, precision, 1e-12);
  EXPECT_NEAR(*s.recall, recall, 1e-12);
  EXPECT_NEAR(*s.f1, f1, 1e-12);
}

}  // namespace

TEST(RelationDataset, ReadsObjectsAsTheTracksTheStagesWouldSee) {
  const auto d = parse_relation_dataset(kData, "hand.json");
  ASSERT_EQ(d.images.size(), 3u);
  ASSERT_EQ(d.images[1].objects.size(), 3u);
  const auto& kiwi = d.images[1].objects[1];
  EXPECT_EQ(kiwi.id, 11);
  EXPECT_EQ(kiwi.track.class_name, "kiwi");
  EXPECT_TRUE(kiwi.has_centroid && kiwi.has_extent && kiwi.has_depth);
  EXPECT_DOUBLE_EQ(kiwi.track.extent_min.z, 0.015625);
  EXPECT_DOUBLE_EQ(kiwi.track.extent_max.z, 0.078125);
  EXPECT_DOUBLE_EQ(kiwi.track.extent_max.y, 0.03125);
  EXPECT_DOUBLE_EQ(kiwi.track.position_now.z, 0.046875);
  EXPECT_DOUBLE_EQ(kiwi.track.depth, 0.7);
  EXPECT_DOUBLE_EQ(kiwi.track.box.width, 44.6);
  // Boxes only: the origin and no depth, as from a detector without depth.
  const auto& cup = d.images[2].objects[0];
  EXPECT_FALSE(cup.has_centroid || cup.has_extent || cup.has_depth);
  EXPECT_EQ(cup.track.position_now.z, 0.0);
  EXPECT_EQ(cup.track.extent_max.x, 0.0);
  EXPECT_EQ(cup.track.depth, 0.0);
  // A centroid without an extent: a point there (as detector.darknet and detector.onnx give with depth).
  const auto p = parse_relation_dataset(R"({"images": [{"objects": [{"id": 1, "class": "a", "box": [0, 0, 1, 1], "centroid": [1, 2, 3]}]}]})", "p.json");
  EXPECT_EQ(p.images[0].objects[0].track.extent_min.y, 2.0);
  EXPECT_EQ(p.images[0].objects[0].track.extent_max.z, 3.0);
  EXPECT_EQ(d.images[0].triples.at(3).predicate, "left of");
  EXPECT_EQ(d.images[0].triples.at(3).where, "images[0].relations[3]");
}

TEST(RelationDataset, GeometricScoresPerRelationAreTheHandComputedOnes) {
  const auto d = parse_relation_dataset(kData, "hand.json");
  const auto m = parse_predicate_mapping(kMapping, "map.yaml");
  GeometricClassifier g;
  const auto ev = evaluate(d, m, Unmapped::kError, {{"sgg2d.geometric", &g}}, 0.0);
  // Pairs: 4 x 3 + 3 x 2 + 2 x 1 = 20. Truth: on {blue-red, kiwi-bowl, cup-table}, next_to {green-red,
  // apple-bowl, bowl-apple}, in {kiwi-bowl}, under {red-blue}; lemon-red's "left of" ignored.
  EXPECT_EQ(ev.stats.images, 3);
  EXPECT_EQ(ev.stats.objects, 9);
  EXPECT_EQ(ev.stats.pairs, 20);
  EXPECT_EQ(ev.stats.annotated_pairs, 7);
  EXPECT_EQ(ev.stats.pairs_with_several, 1);
  EXPECT_EQ(ev.stats.triples, 9);
  EXPECT_EQ(ev.stats.ignored_by_mapping, 1);
  EXPECT_EQ(ev.stats.objects_with_centroid, 7);
  EXPECT_EQ(ev.stats.pairs_without_centroid, 2);
  EXPECT_EQ(ev.support[kOn], 3);
  EXPECT_EQ(ev.support[kNextTo], 3);
  ASSERT_EQ(ev.scores.size(), 3u);  // geometric, never, always on
  const auto& s = ev.scores[0];
  EXPECT_EQ(s.name, "sgg2d.geometric");
  // Verdicts: on {blue-red, cup-table, table-cup}: 2 right; next_to {green-red, red-green, bowl-kiwi,
  // apple-bowl, bowl-apple}: 3 right; in {kiwi-bowl}; under {red-blue}. kiwi-bowl's "on" is missed.
  expect_score(s.relation[kOn], 3, 3, 2, 2.0 / 3, 2.0 / 3, 4.0 / 6, "on");
  expect_score(s.relation[kNextTo], 3, 5, 3, 3.0 / 5, 1.0, 6.0 / 8, "next_to");
  expect_score(s.relation[kIn], 1, 1, 1, 1.0, 1.0, 1.0, "in");
  expect_score(s.relation[kUnder], 1, 1, 1, 1.0, 1.0, 1.0, "under");
  expect_score(s.micro, 8, 10, 7, 7.0 / 10, 7.0 / 8, 14.0 / 18, "micro");
  // never: nothing predicted, precision undefined, recall 0, F1 0.
  const auto& never = ev.scores[1];
  EXPECT_EQ(never.name, "never (baseline)");
  EXPECT_FALSE(never.micro.precision);
  EXPECT_EQ(*never.micro.recall, 0.0);
  EXPECT_EQ(*never.micro.f1, 0.0);
  // always on (on and next_to tie at 3: the first): 20 predicted, 3 right.
  const auto& always = ev.scores[2];
  EXPECT_EQ(always.name, "always on (baseline)");
  expect_score(always.relation[kOn], 3, 20, 3, 3.0 / 20, 1.0, 6.0 / 23, "always on");
  EXPECT_FALSE(always.relation[kNextTo].precision);
  EXPECT_EQ(*always.relation[kNextTo].recall, 0.0);
  expect_score(always.micro, 8, 20, 3, 3.0 / 20, 3.0 / 8, 6.0 / 28, "always micro");
}

TEST(RelationDataset, AUsersOnnxModelIsScoredThroughTheSamePath) {
  // Scores = 0 * features + (0, 0, 0, 0, 3): always under. under: 1 of 20 right.
  using namespace sgflow::testing::onnx;
  Tensor w{"W", {5, kFeatures}, std::vector<float>(static_cast<std::size_t>(5 * kFeatures), 0.0F), {}};
  Tensor b{"B", {5}, {0.0F, 0.0F, 0.0F, 0.0F, 3.0F}, {}};
  Model model;
  model.input_name = "pairs";
  model.input_dims = {-1, kFeatures};
  model.output_name = "scores";
  model.output_dims = {-1, 5};
  model.initializers = {w, b};
  model.nodes = {Node{"Gemm", {"pairs", "W", "B"}, {"scores"}, {{"transB", std::int64_t{1}}}}};
  const std::string path = ::testing::TempDir() + "/always_under.onnx";
  model.save(path);
  OnnxClassifier onnx(path);
  const auto ev = evaluate(parse_relation_dataset(kData, "hand.json"), parse_predicate_mapping(kMapping, "map.yaml"), Unmapped::kError,
                           {{"sgg2d.onnx", &onnx}}, 0.0);
  expect_score(ev.scores[0].relation[kUnder], 1, 20, 1, 1.0 / 20, 1.0, 2.0 / 21, "under");
  EXPECT_EQ(ev.scores[0].relation[kOn].predicted, 0);
  expect_score(ev.scores[0].micro, 8, 20, 1, 1.0 / 20, 1.0 / 8, 2.0 / 28, "micro");
  // Its confidence is the softmax, 1 / (1 + 4 e^-3) = 0.834: a higher --min-confidence makes it none.
  const auto strict = evaluate(parse_relation_dataset(kData, "hand.json"), parse_predicate_mapping(kMapping, "map.yaml"), Unmapped::kError,
                               {{"sgg2d.onnx", &onnx}}, 0.9);
  EXPECT_EQ(strict.scores[0].micro.predicted, 0);
}

TEST(RelationDataset, MappedIgnoredAndUnmappedPredicates) {
  const auto d = parse_relation_dataset(kData, "hand.json");
  GeometricClassifier g;
  // Without a mapping file only the stages' names count: every predicate of the set is unmapped.
  EXPECT_EQ(error_of([&] { (void)evaluate(d, PredicateMapping::identity(), Unmapped::kError, {{"g", &g}}, 0.0); }),
            "hand.json: images[0].relations[0]: predicate 'on top of' is not a relation of the stages (on, next_to, in, under); map the "
            "dataset's predicates with --mapping FILE, or pass --unmapped ignore to leave such triples out");
  // A mapping without "inside": named, with the mapping file.
  const auto partial = parse_predicate_mapping("on top of: on\nbelow: under\nbeside: next_to\nleft of: ignore\n", "partial.yaml");
  EXPECT_EQ(error_of([&] { (void)evaluate(d, partial, Unmapped::kError, {{"g", &g}}, 0.0); }),
            "hand.json: images[1].relations[0]: predicate 'inside' is not in the mapping file partial.yaml (map it to on, next_to, in, under "
            "or ignore there, or pass --unmapped ignore)");
  // --unmapped ignore: kiwi-bowl keeps only "on"; geometric's "in" there is now a false positive.
  const auto ev = evaluate(d, partial, Unmapped::kIgnore, {{"g", &g}}, 0.0);
  EXPECT_EQ(ev.stats.unmapped.at("inside"), 1);
  EXPECT_EQ(ev.stats.pairs_with_several, 0);
  EXPECT_EQ(ev.support[kIn], 0);
  EXPECT_EQ(ev.scores[0].relation[kIn].predicted, 1);
  EXPECT_EQ(*ev.scores[0].relation[kIn].precision, 0.0);
  EXPECT_FALSE(ev.scores[0].relation[kIn].recall);
  EXPECT_EQ(*ev.scores[0].relation[kIn].f1, 0.0);
  // Mapped to ignore: green-red's "beside" dropped, so geometric's next_to there is a false positive.
  const auto no_beside = parse_predicate_mapping("{\"on top of\": \"on\", \"below\": \"under\", \"beside\": \"ignore\", \"inside\": \"in\", \"left of\": \"ignore\"}",
                                                 "json_mapping.json");
  const auto ev2 = evaluate(d, no_beside, Unmapped::kError, {{"g", &g}}, 0.0);
  EXPECT_EQ(ev2.stats.ignored_by_mapping, 4);
  EXPECT_EQ(ev2.support[kNextTo], 0);
  EXPECT_EQ(ev2.scores[0].relation[kNextTo].predicted, 5);
  EXPECT_EQ(ev2.scores[0].relation[kNextTo].tp, 0);
  // Two predicates mapped to one relation on one pair count once.
  const auto twice = parse_relation_dataset(
      R"({"images": [{"objects": [{"id": 1, "class": "a", "box": [0, 0, 1, 1]}, {"id": 2, "class": "b", "box": [0, 0, 1, 1]}],
          "relations": [{"subject": 1, "predicate": "on top of", "object": 2}, {"subject": 1, "predicate": "resting on", "object": 2}]}]})",
      "twice.json");
  const auto ev3 = evaluate(twice, parse_predicate_mapping("on top of: on\nresting on: on\n", "m.yaml"), Unmapped::kError, {{"g", &g}}, 0.0);
  EXPECT_EQ(ev3.support[kOn], 1);
  EXPECT_EQ(ev3.stats.repeated, 1);
}

TEST(RelationDataset, BadMappingFilesAreNamedWithTheLine) {
  EXPECT_EQ(error_of([] { (void)parse_predicate_mapping("on top of: on\nbeside: nextto\n", "m.yaml"); }),
            "m.yaml:2: 'beside': 'nextto' is not on, next_to, in, under or ignore");
  EXPECT_EQ(error_of([] { (void)parse_predicate_mapping("on top of: none\n", "m.yaml"); }), "m.yaml:1: 'on top of': 'none' is not on, next_to, in, under or ignore");
  EXPECT_EQ(error_of([] { (void)parse_predicate_mapping("- on\n- under\n", "m.yaml"); }),
            "m.yaml: expected a map from the dataset's predicate names to on, next_to, in, under or ignore");
  EXPECT_EQ(error_of([] { (void)parse_predicate_mapping("beside: [next_to]\n", "m.yaml"); }), "m.yaml:1: 'beside': expected on, next_to, in, under or ignore");
  EXPECT_EQ(error_of([] { (void)parse_predicate_mapping("a: on\na: under\n", "m.yaml"); }), "m.yaml:2: 'a' is mapped twice");
  EXPECT_EQ(error_of([] { (void)read_predicate_mapping("/nonexistent/m.yaml"); }), "/nonexistent/m.yaml: cannot read");
  EXPECT_NE(error_of([] { (void)parse_predicate_mapping("a: [on\n", "m.yaml"); }).find("m.yaml:"), std::string::npos);
}

TEST(RelationDataset, BadDatasetsAreNamedWithTheJsonPath) {
  auto err = [](const std::string& text) { return error_of([&] { (void)parse_relation_dataset(text, "d.json"); }); };
  const std::string obj = R"({"id": 1, "class": "a", "box": [0, 0, 1, 1]})";
  auto image = [&](const std::string& objects, const std::string& relations = "[]") {
    return R"({"images": [{"objects": [)" + obj + R"(, {"id": 2, "class": "b", "box": [0, 0, 1, 1]}], "relations": []}, {"objects": [)" + objects +
           R"(], "relations": )" + relations + "}]}";
  };
  EXPECT_NO_THROW((void)parse_relation_dataset(image(obj), "d.json"));
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, 1]})")), "d.json: images[1].objects[0].box: expected 4 numbers [x, y, width, height] (pixels)");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, "1", 1]})")), "d.json: images[1].objects[0].box[2]: expected a number");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, -1, 1]})")), "d.json: images[1].objects[0].box: negative width or height");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a"})")), "d.json: images[1].objects[0]: no \"box\"");
  EXPECT_EQ(err(image(R"({"id": 1.5, "class": "a", "box": [0, 0, 1, 1]})")), "d.json: images[1].objects[0].id: expected a whole number");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "", "box": [0, 0, 1, 1]})")), "d.json: images[1].objects[0].class: expected a non-empty string");
  EXPECT_EQ(err(image(obj + ", " + obj)), "d.json: images[1].objects[1].id: 1 is also the id of objects[0]");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, 1, 1], "centroid": [0, 0]})")),
            "d.json: images[1].objects[0].centroid: expected 3 numbers [x, y, z] (metres, z up)");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, 1, 1], "extent": [1, 1, 1]})")),
            "d.json: images[1].objects[0].extent: needs a \"centroid\" (the extent is a box of these sizes centred on it)");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, 1, 1], "centroid": [0, 0, 0], "extent": [1, -1, 1]})")),
            "d.json: images[1].objects[0].extent: negative size");
  EXPECT_EQ(err(image(R"({"id": 1, "class": "a", "box": [0, 0, 1, 1], "depth": 0})")), "d.json: images[1].objects[0].depth: expected a positive number (metres)");
  EXPECT_EQ(err(image(obj, R"([{"subject": 1, "predicate": "on", "object": 7}])")), "d.json: images[1].relations[0].object: no object with id 7 in images[1]");
  EXPECT_EQ(err(image(obj, R"([{"subject": 1, "predicate": "on", "object": 1}])")),
            "d.json: images[1].relations[0]: subject and object are the same object (id 1)");
  EXPECT_EQ(err(image(obj, R"([{"subject": 1, "object": 1}])")), "d.json: images[1].relations[0]: no \"predicate\"");
  EXPECT_EQ(err(image(obj, R"({"subject": 1})")), "d.json: images[1].relations: expected an array");
  EXPECT_EQ(err(R"({"images": [{"objects": {}}]})"), "d.json: images[0].objects: expected an array");
  EXPECT_EQ(err(R"({"images": [{"id": [1], "objects": []}]})"), "d.json: images[0].id: expected a number or a string");
  EXPECT_EQ(err(R"({"images": [{"width": 0, "objects": []}]})"), "d.json: images[0].width: expected a positive number");
  EXPECT_EQ(err(R"({"images": [3]})"), "d.json: images[0]: expected an object");
  EXPECT_EQ(err(R"({"images": []})"), "d.json: \"images\" is empty");
  EXPECT_EQ(err(R"({"pictures": []})"), "d.json: no \"images\" array");
  EXPECT_EQ(err("[1, 2]"), "d.json: expected a relation dataset object {\"images\": [...]}");
  EXPECT_EQ(err("{\"images\": [").rfind("d.json: not JSON (", 0), 0u);
  EXPECT_EQ(err("{\"images\": [], \"x\": 1e400}").rfind("d.json: not JSON (", 0), 0u);  // a number no double holds
  EXPECT_EQ(error_of([] { (void)read_relation_dataset("/nonexistent/d.json"); }), "/nonexistent/d.json: cannot read");
}

TEST(RelationDataset, TheTableAndTheJsonCarryTheFigures) {
  const auto d = parse_relation_dataset(kData, "hand.json");
  const auto m = parse_predicate_mapping(kMapping, "map.yaml");
  GeometricClassifier g;
  const auto ev = evaluate(d, m, Unmapped::kError, {{"sgg2d.geometric", &g}}, 0.0);
  const std::string table = format_table(d, m, ev);
  EXPECT_NE(table.find("sgg2d on hand.json: 3 images, 9 objects, 20 ordered pairs; 8 annotated relations (on 3, next_to 3, in 1, under 1) on 7 pairs\n"),
            std::string::npos) << table;
  EXPECT_NE(table.find("  sgg2d.geometric            next_to           3         5      3     0.600   1.000   0.750\n"), std::string::npos) << table;
  EXPECT_NE(table.find("  sgg2d.geometric            all (micro)       8        10      7     0.700   0.875   0.778\n"), std::string::npos) << table;
  EXPECT_NE(table.find("  never (baseline)           all (micro)       8         0      0         -   0.000   0.000\n"), std::string::npos) << table;
  EXPECT_NE(table.find("2 of 20 pairs lack a centroid"), std::string::npos) << table;
  const std::string json = format_json(d, m, ev);
  EXPECT_NE(json.find(R"("micro":{"support":8,"predicted":10,"tp":7,"precision":0.7,"recall":0.875,"f1":0.7777777777777778})"), std::string::npos) << json;
  EXPECT_NE(json.find(R"j("classifier":"never (baseline)","relations":{"on":{"support":3,"predicted":0,"tp":0,"precision":null,"recall":0.0,"f1":0.0})j"),
            std::string::npos) << json;
}
