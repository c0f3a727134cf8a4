#include "language.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <optional>
#include <set>

namespace sgflow::functional {

namespace {

enum class Kind { kFiller, kStateVerb, kNeg, kSep, kAction, kParticle, kValue, kObject, kModifier };

struct Word {
  Kind kind;
  std::string meaning;  // action/particle/value: on, off, open, closed ("" for a neutral action); object: class; modifier: itself
  bool soft = false;    // a value a later particle overrides ("shut" + "off": off)
};

const std::map<std::string, Word>& lexicon() {
  static const std::map<std::string, Word> w = [] {
    std::map<std::string, Word> m;
    for (const char* f : {"the", "a", "an", "please", "can", "could", "would", "will", "you", "i", "we", "want", "need", "like", "to", "make", "sure",
                          "that", "it", "is", "be", "are", "now", "kindly", "go", "ahead", "for", "me", "just", "should", "have", "has", "do",
                          "does", "so", "its", "my", "our", "this", "wo", "ca", "hey", "robot", "longer", "anymore", "again", "all", "way", "thanks",
                          "thank", "time", "away"})
      m[f] = {Kind::kFiller, ""};
    for (const char* f : {"leave", "keep", "stay", "remain", "ensure"}) m[f] = {Kind::kStateVerb, ""};
    for (const char* f : {"not", "no", "never"}) m[f] = {Kind::kNeg, ""};
    for (const char* f : {"and", "then", "also"}) m[f] = {Kind::kSep, ""};
    for (const char* f : {"turn", "switch", "power", "put", "set", "flip", "get"}) m[f] = {Kind::kAction, ""};
    for (const char* f : {"start", "begin", "run", "launch", "activate", "enable", "ignite"}) m[f] = {Kind::kAction, "on"};
    for (const char* f : {"stop", "halt", "cancel", "end", "pause", "deactivate", "disable", "kill", "extinguish"}) m[f] = {Kind::kAction, "off"};
    m["open"] = {Kind::kAction, "open"};
    m["close"] = {Kind::kAction, "closed"};
    m["shut"] = {Kind::kAction, "closed", true};
    m["on"] = {Kind::kParticle, "on"};
    m["off"] = {Kind::kParticle, "off"};
    m["up"] = {Kind::kParticle, "on"};
    m["down"] = {Kind::kParticle, "off"};
    for (const char* f : {"running", "started", "going", "lit", "burning", "working"}) m[f] = {Kind::kValue, "on"};
    for (const char* f : {"stopped", "dark", "unlit", "idle", "extinguished"}) m[f] = {Kind::kValue, "off"};
    for (const char* f : {"opened", "ajar"}) m[f] = {Kind::kValue, "open"};
    m["closed"] = {Kind::kValue, "closed"};
    for (const auto& [word, cls] : std::vector<std::pair<const char*, const char*>>{{"lamp", "lamp"},
                                                                                  {"light", "lamp"},
                                                                                  {"tv", "tv"},
                                                                                  {"television", "tv"},
                                                                                  {"telly", "tv"},
                                                                                  {"fridge", "fridge"},
                                                                                  {"refrigerator", "fridge"},
                                                                                  {"icebox", "fridge"},
                                                                                  {"microwave", "microwave"},
                                                                                  {"burner", "burner"},
                                                                                  {"hob", "burner"},
                                                                                  {"stove", "stove"},
                                                                                  {"cooktop", "stove"},
                                                                                  {"plant", "plant"},
                                                                                  {"cup", "cup"},
                                                                                  {"mug", "cup"},
                                                                                  {"chair", "chair"}})
      m[word] = {Kind::kObject, cls};
    for (const auto& [word, mod] : std::vector<std::pair<const char*, const char*>>{
             {"desk", "desk"}, {"floor", "floor"}, {"standing", "floor"}, {"wall", "wall"}, {"front", "front"}, {"back", "back"},
             {"rear", "back"}, {"left", "left"}, {"right", "right"}, {"door", "door"}})
      m[word] = {Kind::kModifier, mod};
    return m;
  }();
  return w;
}

std::vector<std::string> tokens(const std::string& text) {
  std::string t;
  for (char c : text) t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const std::string apostrophe : {"n't", "n\xe2\x80\x99t"})  // don't -> do not, can't -> ca not
    for (std::size_t at; (at = t.find(apostrophe)) != std::string::npos;) t.replace(at, apostrophe.size(), " not");
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(cur);
    cur.clear();
  };
  for (char c : t) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') {
      cur += c;
    } else {
      flush();
      if (c == ',' || c == ';') out.push_back("and");
    }
  }
  flush();
  return out;
}

std::string flip(const std::string& v) {
  if (v == "on") return "off";
  if (v == "off") return "on";
  if (v == "open") return "closed";
  if (v == "closed") return "open";
  return v;
}

struct Clause {
  std::string cls, id;                 // the object: a class word or a node id
  std::set<std::string> modifiers;
  std::string value;
  bool soft = false;
  int negations = 0;
  std::vector<std::string> words;
};

// The burner at the asked place, through the spatial edges: front = no burner in front of it, etc.
std::string burner_at(const Graph& g, const std::set<std::string>& m, std::string& error) {
  const bool front = m.count("front"), back = m.count("back"), left = m.count("left"), right = m.count("right");
  if (!(front || back) || !(left || right) || (front && back) || (left && right)) {
    error = "which burner? say front or back, and left or right (or its id)";
    return "";
  }
  auto count = [&](const std::string& b, const char* rel) {
    int n = 0;
    for (const auto& e : g.spatial)
      if (e.to == b && e.relation == rel && g.node(e.from) && g.node(e.from)->cls == "burner") ++n;
    return n;
  };
  for (const auto& n : g.nodes) {
    if (n.cls != "burner") continue;
    const bool is_front = count(n.id, "front") == 0, is_back = count(n.id, "back") == 0;
    const bool is_left = count(n.id, "left") == 0, is_right = count(n.id, "right") == 0;
    if ((front && !is_front) || (back && !is_back) || (left && !is_left) || (right && !is_right)) continue;
    return n.id;
  }
  error = std::string("no burner is at the ") + (front ? "front " : "back ") + (left ? "left" : "right");
  return "";
}

// The node a clause names, or "" with the reason.
std::string ground_object(const Graph& g, const Clause& c, std::string& error) {
  if (!c.id.empty()) return c.id;
  std::set<std::string> m = c.modifiers;
  m.erase("door");
  if (c.cls == "stove") {
    error = "which burner of the stove? say front or back, and left or right";
    return "";
  }
  if (c.cls == "burner") return burner_at(g, m, error);
  std::vector<const Node*> found;
  std::vector<std::string> labels;
  for (const auto& n : g.nodes) {
    if (n.cls != c.cls) continue;
    if (!n.label.empty()) labels.push_back(n.label);
    bool ok = true;
    for (const auto& x : m) ok = ok && n.label == x;
    if (ok) found.push_back(&n);
  }
  if (found.size() == 1) return found[0]->id;
  std::string mods;
  for (const auto& x : m) mods += x + " ";
  if (found.empty()) {
    error = "there is no " + mods + c.cls + " here";
    return "";
  }
  std::string list;
  for (std::size_t i = 0; i < labels.size(); ++i) list += (i ? (i + 1 == labels.size() ? " or " : ", ") : "") + labels[i];
  error = "which " + c.cls + "? " + std::to_string(found.size()) + " match" + (list.empty() ? "" : " (say " + list + ")");
  return "";
}

}  // namespace

Reading read_instruction(const Graph& g, const std::string& instruction) {
  Reading r;
  const auto& lex = lexicon();
  std::set<std::string> ids;
  for (const auto& n : g.nodes) ids.insert(n.id);
  std::vector<Clause> clauses(1);
  std::string previous;  // the word before, for "not" + action
  for (const auto& w : tokens(instruction)) {
    Clause& c = clauses.back();
    c.words.push_back(w);
    if (ids.count(w)) {
      if (!c.cls.empty() || !c.id.empty()) {
        r.refusal = "one object per clause: '" + (c.id.empty() ? c.cls : c.id) + "' and '" + w + "'";
        return r;
      }
      c.id = w;
      previous = w;
      continue;
    }
    const auto it = lex.find(w);
    if (it == lex.end()) {
      if (std::find(r.unknown_words.begin(), r.unknown_words.end(), w) == r.unknown_words.end()) r.unknown_words.push_back(w);
      previous = w;
      continue;
    }
    const Word& word = it->second;
    switch (word.kind) {
      case Kind::kFiller:
      case Kind::kStateVerb:
        break;
      case Kind::kNeg:
        ++c.negations;
        break;
      case Kind::kSep:
        if (!c.cls.empty() || !c.id.empty() || !c.value.empty()) clauses.emplace_back();
        break;
      case Kind::kAction:
        if (lex.count(previous) && lex.at(previous).kind == Kind::kNeg) {
          r.refusal = "'" + previous + " " + w + "' asks for nothing to be done; say the state you want (e.g. 'leave it off')";
          return r;
        }
        [[fallthrough]];
      case Kind::kParticle:
      case Kind::kValue:
        if (word.meaning.empty()) break;
        if (w == "up" && !c.value.empty()) break;  // "open up", "light up": up adds nothing
        if (c.value.empty() || (c.soft && word.kind == Kind::kParticle)) {
          c.value = word.meaning;
          c.soft = word.soft;
        } else if (c.value != word.meaning) {
          r.refusal = "contradictory states in one clause: '" + c.value + "' and '" + word.meaning + "'";
          return r;
        }
        break;
      case Kind::kObject:
        if (w == "light" && c.words.size() == 1 && c.value.empty()) {  // "light the front left burner": the verb
          c.value = "on";
          break;
        }
        if (!c.cls.empty() || !c.id.empty()) {
          r.refusal = "one object per clause: '" + (c.id.empty() ? c.cls : c.id) + "' and '" + w + "'";
          return r;
        }
        c.cls = word.meaning;
        break;
      case Kind::kModifier:
        c.modifiers.insert(word.meaning);
        break;
    }
    previous = w;
  }
  if (!r.unknown_words.empty()) {
    std::string list;
    for (const auto& u : r.unknown_words) list += (list.empty() ? "'" : ", '") + u + "'";
    r.refusal = "could not read " + list;
    return r;
  }
  if (clauses.back().cls.empty() && clauses.back().id.empty() && clauses.back().value.empty() && clauses.size() > 1) clauses.pop_back();
  std::string inherited;
  for (auto& c : clauses) {
    if (c.cls.empty() && c.id.empty()) {
      r.refusal = "no object named" + std::string(c.value.empty() ? "" : " to be " + c.value) + (c.words.empty() ? "" : " in '" + [&] {
        std::string s;
        for (const auto& x : c.words) s += (s.empty() ? "" : " ") + x;
        return s;
      }() + "'");
      return r;
    }
    if (c.value.empty()) c.value = inherited;
    if (c.value.empty()) {
      r.refusal = "no state asked for the " + (c.id.empty() ? c.cls : c.id) + " (on, off, open, closed, start, stop)";
      return r;
    }
    inherited = c.value;
    std::string error;
    const std::string node = ground_object(g, c, error);
    if (node.empty()) {
      r.refusal = error;
      return r;
    }
    const std::string value = c.negations % 2 ? flip(c.value) : c.value;
    const Node* n = g.node(node);
    const std::string cls = n ? n->cls : c.cls;
    std::string attribute;
    if (value == "open" || value == "closed") attribute = "door";
    else if (cls == "microwave") attribute = "running";
    else attribute = "power";
    if (c.modifiers.count("door") && attribute != "door") {
      r.refusal = "a door is open or closed, not " + value;
      return r;
    }
    r.goal.push_back({node, attribute, value});
  }
  r.understood = true;
  return r;
}

Reading keyword_baseline(const Graph& g, const std::string& instruction) {
  Reading r;
  std::string s;
  for (char c : instruction) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto has = [&](const char* w) { return s.find(w) != std::string::npos; };
  auto first = [&](const char* cls) {
    for (const auto& n : g.nodes)
      if (n.cls == cls) return n.id;
    return std::string();
  };
  std::string node, attribute = "power", value = "on";
  if (has("burner")) {
    std::set<std::string> m;
    for (const char* x : {"front", "back", "left", "right"})
      if (has(x)) m.insert(x);
    std::string error;
    node = burner_at(g, m, error);
    if (node.empty()) r.refusal = error;
  } else if (has("lamp") || has("light")) {
    node = first("lamp");
  } else if (has("tv") || has("television")) {
    node = first("tv");
  } else if (has("fridge")) {
    node = first("fridge");
    attribute = "door";
    value = "open";
  } else if (has("microwave")) {
    node = first("microwave");
    attribute = "running";
  } else {
    r.refusal = "no keyword (burner, lamp, light, tv, television, fridge, microwave) in '" + instruction + "'";
  }
  if (node.empty()) return r;
  r.goal.push_back({node, attribute, value});
  r.understood = true;
  return r;
}

}  // namespace sgflow::functional
