#include "relation_dataset.hpp"

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <utility>

namespace sgflow::sgg2d {

namespace {

using nlohmann::json;

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The four relations, for messages.
const char* const kRelationList = "on, next_to, in, under";

// Field readers over one file: every error names the file and the JSON path of the element.
struct Reader {
  const std::string& source;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const { throw std::runtime_error(source + ": " + where + ": " + what); }
  const json* find(const json& o, const char* key) const {
    const auto it = o.find(key);
    return it == o.end() ? nullptr : &*it;
  }
  const json& field(const json& o, const std::string& where, const char* key) const {
    const json* v = find(o, key);
    if (v == nullptr) fail(where, std::string("no \"") + key + "\"");
    return *v;
  }
  long long whole(const json& v, const std::string& where) const {
    if (!v.is_number_integer()) fail(where, "expected a whole number");
    return v.get<long long>();
  }
  double number(const json& v, const std::string& where) const {
    if (!v.is_number()) fail(where, "expected a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(where, "not a finite number");
    return d;
  }
  std::string text(const json& v, const std::string& where) const {
    if (!v.is_string() || v.get<std::string>().empty()) fail(where, "expected a non-empty string");
    return v.get<std::string>();
  }
  // An array of exactly n numbers; `shape` says what is expected.
  std::vector<double> numbers(const json& v, const std::string& where, std::size_t n, const std::string& shape) const {
    if (!v.is_array() || v.size() != n) fail(where, "expected " + shape);
    std::vector<double> out;
    for (std::size_t k = 0; k < n; ++k) out.push_back(number(v[k], where + "[" + std::to_string(k) + "]"));
    return out;
  }
};

DatasetObject read_object(const Reader& r, const json& o, const std::string& where) {
  if (!o.is_object()) r.fail(where, "expected an object");
  DatasetObject d;
  d.id = r.whole(r.field(o, where, "id"), where + ".id");
  auto& t = d.track;
  t.class_name = r.text(r.field(o, where, "class"), where + ".class");
  t.visible = true;
  t.observations = 1;
  t.score = 1.0;
  const auto b = r.numbers(r.field(o, where, "box"), where + ".box", 4, "4 numbers [x, y, width, height] (pixels)");
  if (b[2] < 0 || b[3] < 0) r.fail(where + ".box", "negative width or height");
  t.box = {b[0], b[1], b[2], b[3]};
  // No centroid: position and extent stay at the origin, as a detector without depth leaves them.
  if (const json* c = r.find(o, "centroid")) {
    const auto p = r.numbers(*c, where + ".centroid", 3, "3 numbers [x, y, z] (metres, z up)");
    t.position = t.position_now = {p[0], p[1], p[2]};
    t.extent_min = t.extent_max = t.position_now;  // a point, as detector.darknet and detector.onnx give with depth
    d.has_centroid = true;
  }
  if (const json* e = r.find(o, "extent")) {
    const auto s = r.numbers(*e, where + ".extent", 3, "3 sizes [x, y, z] (metres)");
    if (s[0] < 0 || s[1] < 0 || s[2] < 0) r.fail(where + ".extent", "negative size");
    if (!d.has_centroid) r.fail(where + ".extent", "needs a \"centroid\" (the extent is a box of these sizes centred on it)");
    const auto& c = t.position_now;
    t.extent_min = {c.x - s[0] / 2, c.y - s[1] / 2, c.z - s[2] / 2};
    t.extent_max = {c.x + s[0] / 2, c.y + s[1] / 2, c.z + s[2] / 2};
    d.has_extent = true;
  }
  if (const json* v = r.find(o, "depth")) {
    const double z = r.number(*v, where + ".depth");
    if (z <= 0) r.fail(where + ".depth", "expected a positive number (metres)");
    t.depth = z;
    d.has_depth = true;
  }
  return d;
}

DatasetImage read_image(const Reader& r, const json& im, const std::string& where) {
  if (!im.is_object()) r.fail(where, "expected an object");
  DatasetImage out;
  out.where = where;
  if (const json* id = r.find(im, "id"); id != nullptr && !id->is_number() && !id->is_string()) r.fail(where + ".id", "expected a number or a string");
  for (const char* key : {"width", "height"}) {
    if (const json* v = r.find(im, key); v != nullptr && r.number(*v, where + "." + key) <= 0) r.fail(where + "." + key, "expected a positive number");
  }
  const json& objects = r.field(im, where, "objects");
  if (!objects.is_array()) r.fail(where + ".objects", "expected an array");
  std::unordered_map<long long, std::size_t> index_of;
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const std::string w = where + ".objects[" + std::to_string(k) + "]";
    out.objects.push_back(read_object(r, objects[k], w));
    out.objects.back().track.id = static_cast<unsigned long>(k);
    const auto [it, fresh] = index_of.emplace(out.objects.back().id, k);
    if (!fresh) r.fail(w + ".id", std::to_string(out.objects.back().id) + " is also the id of objects[" + std::to_string(it->second) + "]");
  }
  const json* relations = r.find(im, "relations");
  if (relations == nullptr) return out;
  if (!relations->is_array()) r.fail(where + ".relations", "expected an array");
  for (std::size_t k = 0; k < relations->size(); ++k) {
    const std::string w = where + ".relations[" + std::to_string(k) + "]";
    const json& t = (*relations)[k];
    if (!t.is_object()) r.fail(w, "expected an object {\"subject\", \"predicate\", \"object\"}");
    DatasetTriple triple;
    triple.where = w;
    triple.subject = r.whole(r.field(t, w, "subject"), w + ".subject");
    triple.predicate = r.text(r.field(t, w, "predicate"), w + ".predicate");
    triple.object = r.whole(r.field(t, w, "object"), w + ".object");
    for (const auto& [key, id] : {std::pair<const char*, long long>{"subject", triple.subject}, {"object", triple.object}}) {
      if (index_of.count(id) == 0) r.fail(w + "." + key, "no object with id " + std::to_string(id) + " in " + where);
    }
    if (triple.subject == triple.object) r.fail(w, "subject and object are the same object (id " + std::to_string(triple.subject) + ")");
    out.triples.push_back(std::move(triple));
  }
  return out;
}

// The mapped relation of a triple's predicate: 1..4, PredicateMapping::kIgnore, or -1 when unmapped.
int mapped(const PredicateMapping& m, const std::string& predicate) {
  const auto it = m.relation_of.find(predicate);
  return it == m.relation_of.end() ? -1 : it->second;
}

std::string unmapped_message(const RelationDataset& data, const PredicateMapping& m, const DatasetTriple& t) {
  std::string head = data.source + ": " + t.where + ": predicate '" + t.predicate + "' ";
  if (m.source.empty()) {
    return head + "is not a relation of the stages (" + kRelationList +
           "); map the dataset's predicates with --mapping FILE, or pass --unmapped ignore to leave such triples out";
  }
  return head + "is not in the mapping file " + m.source + " (map it to " + kRelationList + " or ignore there, or pass --unmapped ignore)";
}

}  // namespace

RelationDataset parse_relation_dataset(const std::string& text, const std::string& source) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number no double holds
    throw std::runtime_error(source + ": not JSON (" + std::string(e.what()) + ")");
  }
  const Reader r{source};
  if (!root.is_object()) throw std::runtime_error(source + ": expected a relation dataset object {\"images\": [...]}");
  const json* images = r.find(root, "images");
  if (images == nullptr || !images->is_array()) throw std::runtime_error(source + ": no \"images\" array");
  if (images->empty()) throw std::runtime_error(source + ": \"images\" is empty");
  RelationDataset out;
  out.source = source;
  for (std::size_t i = 0; i < images->size(); ++i) out.images.push_back(read_image(r, (*images)[i], "images[" + std::to_string(i) + "]"));
  return out;
}

RelationDataset read_relation_dataset(const std::string& path) { return parse_relation_dataset(read_text(path), path); }

PredicateMapping PredicateMapping::identity() {
  PredicateMapping m;
  for (std::size_t k = 1; k < kRelationCount; ++k) m.relation_of[kRelations[k]] = static_cast<int>(k);
  return m;
}

PredicateMapping parse_predicate_mapping(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(source + ":" + std::to_string(e.mark.line + 1) + ": not YAML or JSON (" + e.msg + ")");
  }
  if (!root.IsMap()) {
    throw std::runtime_error(source + ": expected a map from the dataset's predicate names to on, next_to, in, under or ignore");
  }
  PredicateMapping m;
  m.source = source;
  for (const auto& kv : root) {
    const std::string line = source + ":" + std::to_string(kv.first.Mark().line + 1) + ": ";
    if (!kv.first.IsScalar() || kv.first.Scalar().empty()) throw std::runtime_error(line + "expected a predicate name");
    const std::string name = kv.first.Scalar();
    if (!kv.second.IsScalar()) throw std::runtime_error(line + "'" + name + "': expected on, next_to, in, under or ignore");
    const std::string value = kv.second.Scalar();
    const int r = value == "ignore" ? PredicateMapping::kIgnore : relation_index(value);
    if (r < 0 || (r == 0 && value != "ignore")) {
      throw std::runtime_error(line + "'" + name + "': '" + value + "' is not on, next_to, in, under or ignore");
    }
    if (!m.relation_of.emplace(name, r).second) throw std::runtime_error(line + "'" + name + "' is mapped twice");
  }
  return m;
}

PredicateMapping read_predicate_mapping(const std::string& path) { return parse_predicate_mapping(read_text(path), path); }

// ---- scoring -------------------------------------------------------------------------------------------

namespace {

struct Tally {
  std::array<long, kRelationCount> support{}, predicted{}, tp{};
};

RelationScore finish(long support, long predicted, long tp) {
  RelationScore s;
  s.support = support;
  s.predicted = predicted;
  s.tp = tp;
  if (predicted > 0) s.precision = static_cast<double>(tp) / static_cast<double>(predicted);
  if (support > 0) s.recall = static_cast<double>(tp) / static_cast<double>(support);
  const long fp = predicted - tp, fn = support - tp;
  if (2 * tp + fp + fn > 0) s.f1 = 2.0 * static_cast<double>(tp) / static_cast<double>(2 * tp + fp + fn);
  return s;
}

ClassifierScores finish(const std::string& name, const Tally& t) {
  ClassifierScores c;
  c.name = name;
  long support = 0, predicted = 0, tp = 0;
  for (std::size_t r = 1; r < kRelationCount; ++r) {
    c.relation[r] = finish(t.support[r], t.predicted[r], t.tp[r]);
    support += t.support[r];
    predicted += t.predicted[r];
    tp += t.tp[r];
  }
  c.micro = finish(support, predicted, tp);
  return c;
}

}  // namespace

Evaluation evaluate(const RelationDataset& data, const PredicateMapping& mapping, Unmapped unmapped, const std::vector<NamedClassifier>& classifiers,
                    double min_confidence) {
  Evaluation ev;
  auto& st = ev.stats;
  // First the predicates, so that an unmapped one is reported before any classifier runs.
  for (const auto& im : data.images) {
    for (const auto& t : im.triples) {
      const int r = mapped(mapping, t.predicate);
      if (r < 0 && unmapped == Unmapped::kError) throw std::runtime_error(unmapped_message(data, mapping, t));
    }
  }
  std::vector<Tally> tallies(classifiers.size());
  for (const auto& im : data.images) {
    ++st.images;
    const std::size_t n = im.objects.size();
    std::unordered_map<long long, std::size_t> index_of;
    for (std::size_t k = 0; k < n; ++k) {
      const auto& o = im.objects[k];
      index_of[o.id] = k;
      ++st.objects;
      st.objects_with_centroid += o.has_centroid ? 1 : 0;
      st.objects_with_extent += o.has_extent ? 1 : 0;
      st.objects_with_depth += o.has_depth ? 1 : 0;
    }
    // Truth of the ordered pair (a, b) at a * n + b.
    std::vector<std::array<bool, kRelationCount>> truth(n * n);
    for (const auto& t : im.triples) {
      ++st.triples;
      const int r = mapped(mapping, t.predicate);
      if (r < 0) {
        ++st.unmapped[t.predicate];
        continue;
      }
      if (r == PredicateMapping::kIgnore) {
        ++st.ignored_by_mapping;
        continue;
      }
      auto& cell = truth[index_of.at(t.subject) * n + index_of.at(t.object)][static_cast<std::size_t>(r)];
      if (cell) ++st.repeated;
      cell = true;
    }
    std::vector<std::array<float, kFeatures>> x;
    std::vector<std::size_t> cell_of;
    for (std::size_t a = 0; a < n; ++a) {
      for (std::size_t b = 0; b < n; ++b) {
        if (a == b) continue;
        x.push_back(pair_features(im.objects[a].track, im.objects[b].track));
        cell_of.push_back(a * n + b);
        ++st.pairs;
        st.pairs_without_centroid += im.objects[a].has_centroid && im.objects[b].has_centroid ? 0 : 1;
        int relations = 0;
        for (std::size_t r = 1; r < kRelationCount; ++r) {
          if (!truth[a * n + b][r]) continue;
          ++relations;
          ++ev.support[r];
        }
        st.annotated_pairs += relations > 0 ? 1 : 0;
        st.pairs_with_several += relations > 1 ? 1 : 0;
      }
    }
    for (std::size_t c = 0; c < classifiers.size(); ++c) {
      const auto verdicts = classifiers[c].classifier->classify(x);
      if (verdicts.size() != x.size()) {
        throw std::runtime_error(classifiers[c].name + ": " + std::to_string(verdicts.size()) + " verdicts for " + std::to_string(x.size()) + " pairs");
      }
      auto& tally = tallies[c];
      for (std::size_t k = 0; k < x.size(); ++k) {
        const auto& cell = truth[cell_of[k]];
        for (std::size_t r = 1; r < kRelationCount; ++r) tally.support[r] += cell[r] ? 1 : 0;
        const int v = verdicts[k].relation;
        if (v <= 0 || v >= static_cast<int>(kRelationCount) || verdicts[k].confidence < min_confidence) continue;
        const auto p = static_cast<std::size_t>(v);
        ++tally.predicted[p];
        tally.tp[p] += cell[p] ? 1 : 0;
      }
    }
  }
  for (std::size_t c = 0; c < classifiers.size(); ++c) ev.scores.push_back(finish(classifiers[c].name, tallies[c]));
  // The baselines follow from the support alone.
  Tally never, always;
  std::size_t best = 1;
  for (std::size_t r = 1; r < kRelationCount; ++r) {
    never.support[r] = always.support[r] = ev.support[r];
    if (ev.support[r] > ev.support[best]) best = r;
  }
  always.predicted[best] = st.pairs;
  always.tp[best] = ev.support[best];
  ev.scores.push_back(finish("never (baseline)", never));
  ev.scores.push_back(finish(std::string("always ") + kRelations[best] + " (baseline)", always));
  return ev;
}

// ---- output --------------------------------------------------------------------------------------------

namespace {

std::string fixed(const std::optional<double>& v) {
  if (!v) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", *v);
  return buf;
}

std::string counts_text(const std::map<std::string, int>& m) {
  std::string out;
  for (const auto& [name, n] : m) out += (out.empty() ? "" : ", ") + ("'" + name + "' " + std::to_string(n));
  return out;
}

}  // namespace

std::string format_table(const RelationDataset& data, const PredicateMapping& mapping, const Evaluation& ev) {
  const auto& st = ev.stats;
  std::string out;
  char line[512];
  long annotated = 0;
  std::string per;
  for (std::size_t r = 1; r < kRelationCount; ++r) {
    annotated += ev.support[r];
    per += (per.empty() ? "" : ", ") + std::string(kRelations[r]) + " " + std::to_string(ev.support[r]);
  }
  auto count = [](long n, const char* one, const char* many) { return std::to_string(n) + " " + (n == 1 ? one : many); };
  out += "sgg2d on " + data.source + ": " + count(st.images, "image", "images") + ", " + count(st.objects, "object", "objects") + ", " +
         count(st.pairs, "ordered pair", "ordered pairs") + "; " + count(annotated, "annotated relation", "annotated relations") + " (" + per + ") on " +
         count(st.annotated_pairs, "pair", "pairs") + "\n";
  out += "  predicates: " + (mapping.source.empty() ? std::string("the stages' relation names (no --mapping)") : "mapped by " + mapping.source);
  std::snprintf(line, sizeof line, "; %d triples, %d mapped to ignore", st.triples, st.ignored_by_mapping);
  out += line;
  if (!st.unmapped.empty()) out += "; left out unmapped (--unmapped ignore): " + counts_text(st.unmapped);
  if (st.repeated > 0) out += "; " + std::to_string(st.repeated) + " repeat a relation already on their pair (counted once)";
  out += "\n";
  if (st.pairs_with_several > 0) {
    std::snprintf(line, sizeof line, "  pairs with several relations: %ld (a classifier gives each pair one verdict, so at most one of them is recalled)\n",
                  st.pairs_with_several);
    out += line;
  }
  std::snprintf(line, sizeof line, "  3D: centroid on %d of %d objects, extent on %d, depth on %d", st.objects_with_centroid, st.objects, st.objects_with_extent,
                st.objects_with_depth);
  out += line;
  if (st.pairs_without_centroid > 0) {
    std::snprintf(line, sizeof line,
                  "; %ld of %ld pairs lack a centroid on one or both objects (zeros in their 3D features, as from a detector without depth)",
                  st.pairs_without_centroid, st.pairs);
    out += line;
  }
  out += "\n";
  std::snprintf(line, sizeof line, "  %-26s %-11s %7s %9s %6s %9s %7s %7s\n", "classifier", "relation", "support", "predicted", "TP", "precision", "recall", "F1");
  out += line;
  for (const auto& c : ev.scores) {
    auto row = [&](const char* relation, const RelationScore& s) {
      std::snprintf(line, sizeof line, "  %-26s %-11s %7ld %9ld %6ld %9s %7s %7s\n", c.name.c_str(), relation, s.support, s.predicted, s.tp, fixed(s.precision).c_str(),
                    fixed(s.recall).c_str(), fixed(s.f1).c_str());
      out += line;
    };
    for (std::size_t r = 1; r < kRelationCount; ++r) row(kRelations[r], c.relation[r]);
    row("all (micro)", c.micro);
  }
  return out;
}

std::string format_json(const RelationDataset& data, const PredicateMapping& mapping, const Evaluation& ev) {
  using ordered = nlohmann::ordered_json;
  const auto& st = ev.stats;
  auto value = [](const std::optional<double>& v) { return v ? ordered(*v) : ordered(nullptr); };
  auto score_json = [&](const RelationScore& s) {
    ordered o;
    o["support"] = s.support;
    o["predicted"] = s.predicted;
    o["tp"] = s.tp;
    o["precision"] = value(s.precision);
    o["recall"] = value(s.recall);
    o["f1"] = value(s.f1);
    return o;
  };
  ordered root;
  root["dataset"] = data.source;
  root["mapping"] = mapping.source.empty() ? ordered(nullptr) : ordered(mapping.source);
  root["images"] = st.images;
  root["objects"] = st.objects;
  root["pairs"] = st.pairs;
  root["annotated_pairs"] = st.annotated_pairs;
  root["pairs_with_several"] = st.pairs_with_several;
  root["pairs_without_centroid"] = st.pairs_without_centroid;
  root["triples"] = st.triples;
  root["ignored_by_mapping"] = st.ignored_by_mapping;
  ordered left = ordered::object();
  for (const auto& [name, n] : st.unmapped) left[name] = n;
  root["unmapped"] = left;
  root["objects_with_centroid"] = st.objects_with_centroid;
  root["objects_with_extent"] = st.objects_with_extent;
  root["objects_with_depth"] = st.objects_with_depth;
  ordered list = ordered::array();
  for (const auto& c : ev.scores) {
    ordered o;
    o["classifier"] = c.name;
    ordered rel;
    for (std::size_t r = 1; r < kRelationCount; ++r) rel[kRelations[r]] = score_json(c.relation[r]);
    o["relations"] = rel;
    o["micro"] = score_json(c.micro);
    list.push_back(o);
  }
  root["scores"] = list;
  return root.dump() + "\n";
}

}  // namespace sgflow::sgg2d
