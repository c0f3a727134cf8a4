// The building planners' instruction front end (language.hpp). Separate from the grammar of
// tasks.cpp's parse_instruction (kept for the generated templates) and from the judge.
#include "language.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace sgflow::building {

namespace {

// ----------------------------------------------------------------------------------------------------
// Words.

std::vector<std::string> tokenize(const std::string& text) {
  std::string s;
  for (char c : text) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto replace_all = [&](const std::string& from, const std::string& to) {
    for (std::string::size_type at = 0; (at = s.find(from, at)) != std::string::npos; at += to.size()) s.replace(at, from.size(), to);
  };
  replace_all("can't", "can not");
  replace_all("won't", "will not");
  replace_all("n't", " not");
  std::vector<std::string> out;
  std::string w;
  auto flush = [&] {
    if (!w.empty()) out.push_back(w);
    w.clear();
  };
  for (std::size_t k = 0; k < s.size(); ++k) {
    const char c = s[k];
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') {
      w += c;
    } else if (c == '\'') {  // "kitchen's" -> "kitchen"
      flush();
      if (k + 1 < s.size() && s[k + 1] == 's' && (k + 2 == s.size() || !std::isalnum(static_cast<unsigned char>(s[k + 2])))) ++k;
    } else {
      flush();
      if (c == ',' || c == ';' || c == '.' || c == '!' || c == '?') out.emplace_back(c == ',' ? "," : ";");
    }
  }
  flush();
  return out;
}

bool is_id(const std::string& w) {  // kitchen_11, potted_plant_38
  const auto cut = w.find_last_of('_');
  if (cut == std::string::npos || cut == 0 || cut + 1 == w.size() || !std::isalpha(static_cast<unsigned char>(w[0]))) return false;
  return std::all_of(w.begin() + static_cast<std::ptrdiff_t>(cut) + 1, w.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

const std::set<std::string> kPlaceVerbs{"move", "bring", "put", "place", "carry", "take", "set", "get", "drop", "store", "deliver"};
const std::set<std::string> kSwitchVerbs{"turn", "switch", "power", "flip"};
const std::map<std::string, bool> kOnOffVerbs{{"start", true}, {"run", true}, {"stop", false}};
const std::map<std::string, bool> kDoorVerbs{{"open", true}, {"close", false}, {"shut", false}};
const std::set<std::string> kStateMarkers{"make", "sure", "ensure", "check", "see", "leave", "keep", "have", "should", "must", "is", "are", "be",
                                          "stays", "stay", "remains", "remain", "want", "that", "it", "needs", "need", "left", "kept", "gets"};
const std::map<std::string, std::string> kStateWords{{"on", "on"}, {"off", "off"}, {"running", "on"}, {"open", "open"}, {"opened", "open"},
                                                     {"closed", "closed"}, {"shut", "closed"}};
const std::set<std::string> kNegations{"not", "never", "no"};
const std::set<std::string> kFillers{"please", "kindly", "can", "could", "would", "will", "you", "i", "we", "me", "now", "just", "also", "for", "go", "ahead",
                                     "thanks", "thank", "do", "right", "away", "then", "afterwards", "finally", "first", "next"};
const std::map<std::string, std::string> kPreps{{"to", "to"},       {"onto", "on"},    {"on", "on"},   {"into", "in"},  {"in", "in"},
                                                {"inside", "in"},   {"at", "at"},      {"upon", "on"}, {"from", "from"}, {"near", "near"},
                                                {"beside", "near"}, {"by", "near"}};
const std::set<std::string> kDestPreps{"to", "on", "in", "at"};

// Words for classes: tried in order, the first class the building has wins.
const std::map<std::string, std::vector<std::string>> kSynonyms{
    {"refrigerator", {"fridge", "refrigerator"}}, {"fridge", {"fridge", "refrigerator"}}, {"icebox", {"fridge", "refrigerator"}},
    {"tap", {"sink"}},                            {"faucet", {"sink"}},                   {"basin", {"sink"}},
    {"sofa", {"couch", "sofa"}},                  {"couch", {"couch", "sofa"}},           {"settee", {"couch", "sofa"}},
    {"mug", {"mug", "cup"}},                      {"cup", {"cup", "mug"}},                {"closet", {"wardrobe", "closet"}},
    {"bookshelf", {"shelf", "bookshelf"}},        {"shelf", {"shelf", "bookshelf"}},      {"television", {"tv", "television"}},
    {"telly", {"tv", "television"}},              {"teddy", {"teddy_bear"}},              {"lavatory", {"toilet"}},
    {"loo", {"toilet"}},                          {"hallway", {"corridor", "hallway"}},   {"hall", {"corridor", "hallway"}},
    {"stairs", {"staircase"}},                    {"stairway", {"staircase"}},            {"stairwell", {"staircase"}},
    {"lounge", {"living_room"}},                  {"washroom", {"bathroom"}},             {"restroom", {"bathroom"}},
    {"cooler", {"fridge", "refrigerator"}},       {"bin", {"trash_can", "bin"}},          {"microwave_oven", {"microwave"}},
};

std::string spaced(const std::string& cls) {
  std::string s = cls;
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

std::string quoted_list(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t k = 0; k < v.size(); ++k) s += (k ? (k + 1 == v.size() ? " and " : ", ") : "") + ("'" + v[k] + "'");
  return s;
}

// ----------------------------------------------------------------------------------------------------
// The building as the front end sees it.

enum class Kind { kItem, kAsset, kRoom, kFloor };

struct Lexicon {
  const Building& b;
  std::map<std::string, std::vector<std::string>> items, assets, rooms;  // class -> ids
  std::map<std::string, int> distance;                                   // room -> gotos from the agent

  explicit Lexicon(const Building& building) : b(building) {
    for (const auto& i : b.items) items[node_class(i.id)].push_back(i.id);
    for (const auto& s : b.assets) assets[node_class(s.id)].push_back(s.id);
    for (const auto& r : b.rooms) rooms[node_class(r.id)].push_back(r.id);
    std::map<std::string, std::vector<std::string>> adj;
    for (const auto& [x, y] : b.connections) {
      adj[x].push_back(y);
      adj[y].push_back(x);
    }
    std::vector<std::string> frontier{b.agent.room};
    distance[b.agent.room] = 0;
    while (!frontier.empty()) {
      std::vector<std::string> next;
      for (const auto& r : frontier)
        for (const auto& n : adj[r])
          if (distance.emplace(n, distance[r] + 1).second) next.push_back(n);
      frontier = std::move(next);
    }
  }
  [[nodiscard]] bool has_class(const std::string& c) const { return items.count(c) || assets.count(c) || rooms.count(c); }
  [[nodiscard]] std::string room_of(const std::string& id) const {
    if (const Item* i = b.item(id)) return b.room_of_item(*i);
    if (const Asset* s = b.asset(id)) return s->room;
    if (b.room(id)) return id;
    return "";
  }
  [[nodiscard]] std::string floor_of(const std::string& id) const {
    const Room* r = b.room(room_of(id));
    return r ? r->floor : "";
  }
  [[nodiscard]] int far(const std::string& id) const {
    const auto it = distance.find(room_of(id));
    return it == distance.end() ? 1 << 20 : it->second;
  }
  [[nodiscard]] std::string where(const std::string& id) const {  // "at shelf_21 in living_room_12"
    if (const Item* i = b.item(id)) return i->at.empty() ? "in the agent's hand" : (b.asset(i->at) ? "at " + i->at + " in " + room_of(id) : "in " + i->at);
    if (const Asset* s = b.asset(id)) return "in " + s->room;
    return "";
  }
  // The classes a head noun (words joined by '_') may mean; `plural` is set when it was read as one.
  [[nodiscard]] std::vector<std::string> classes(const std::string& noun, bool& plural) const {
    auto known = [&](const std::string& w) {
      std::vector<std::string> out;
      if (has_class(w)) out.push_back(w);
      if (auto it = kSynonyms.find(w); it != kSynonyms.end())
        for (const auto& c : it->second)
          if (has_class(c) && std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
      return out;
    };
    plural = false;
    auto found = known(noun);
    if (!found.empty()) return {found[0]};
    for (const std::string& cut : {std::string("es"), std::string("s")}) {
      if (noun.size() > cut.size() + 1 && noun.compare(noun.size() - cut.size(), cut.size(), cut) == 0) {
        found = known(noun.substr(0, noun.size() - cut.size()));
        if (!found.empty()) {
          plural = true;
          return {found[0]};
        }
      }
    }
    // A last word naming one class only: "bear" -> teddy_bear.
    std::set<std::string> tails;
    for (const auto* m : {&items, &assets, &rooms})
      for (const auto& [c, ids] : *m)
        if (c.size() > noun.size() && c.compare(c.size() - noun.size() - 1, noun.size() + 1, "_" + noun) == 0) tails.insert(c);
    if (tails.size() == 1) return {*tails.begin()};
    return {};
  }
  [[nodiscard]] std::vector<std::string> ids_of(const std::string& cls, Kind kind) const {
    const auto& m = kind == Kind::kItem ? items : kind == Kind::kAsset ? assets : rooms;
    const auto it = m.find(cls);
    return it == m.end() ? std::vector<std::string>{} : it->second;
  }
};

// A noun phrase, grounded: the nodes it may denote, with how many it asks for.
struct Denoted {
  Kind kind = Kind::kItem;
  std::vector<std::string> ids;  // candidates after every qualifier (floors: floor ids)
  std::string cls;               // "" for an id or a floor
  enum class Det { kDefinite, kIndefinite, kAll } det = Det::kDefinite;
  int count = 1;
  bool qualified = false;        // a qualifier or modifier narrowed the class
  std::string text;              // the phrase as written
};

struct Failure {
  Reading::Outcome outcome;
  std::string reason;
  std::vector<std::string> unread;
};

struct Segment {
  std::string prep;  // "" for the head
  std::vector<std::string> words;
};

std::string joined(const std::vector<std::string>& w) {
  std::string s;
  for (const auto& x : w) s += (s.empty() ? "" : " ") + x;
  return s;
}

class Reader {
 public:
  explicit Reader(const Building& b) : lex_(b) {}

  Reading read(const std::string& instruction) {
    Reading r;
    const auto tokens = tokenize(instruction);
    for (const auto& clause : clauses(tokens)) read_clause(clause);
    if (!unread_.empty()) {
      r.outcome = Reading::Outcome::kRefused;
      r.unread = unread_;
      r.reason = "could not read " + quoted_list(unread_);
      return r;
    }
    if (failure_) {
      r.outcome = failure_->outcome;
      r.reason = failure_->reason;
      return r;
    }
    if (goals_.empty()) {
      r.outcome = Reading::Outcome::kRefused;
      r.reason = "the instruction asks for nothing to be done";
      return r;
    }
    // One object in two places (a later state of one asset replaces an earlier one: see state_goal).
    for (std::size_t x = 0; x < goals_.size(); ++x)
      for (std::size_t y = x + 1; y < goals_.size(); ++y) {
        const Goal& g = goals_[x];
        const Goal& h = goals_[y];
        if (!g.item.empty() && g.item == h.item && g.asset != h.asset) {
          r.reason = g.item + " cannot be both at " + g.asset + " and at " + h.asset;
          return r;
        }
      }
    r.outcome = Reading::Outcome::kGoals;
    r.goals = goals_;
    return r;
  }

 private:
  Lexicon lex_;
  std::vector<Goal> goals_;
  std::vector<std::string> unread_;
  std::optional<Failure> failure_;

  void unread(const std::string& w) {
    if (std::find(unread_.begin(), unread_.end(), w) == unread_.end()) unread_.push_back(w);
  }
  void fail(Reading::Outcome o, const std::string& reason) {
    if (!failure_) failure_ = Failure{o, reason, {}};
  }
  void refuse(const std::string& reason) { fail(Reading::Outcome::kRefused, reason); }
  void impossible(const std::string& reason) { fail(Reading::Outcome::kImpossible, reason); }

  static bool verbish(const std::string& w) {
    return kPlaceVerbs.count(w) || kSwitchVerbs.count(w) || kOnOffVerbs.count(w) || kDoorVerbs.count(w) || w == "make" || w == "ensure" || w == "leave" ||
           w == "keep" || w == "do" || w == "never" || w == "please" || w == "check";
  }

  // Clauses: split at ';' / '.', at "then", and at ',' / "and" when a verb follows; a comma inside a list
  // of objects reads as "and".
  static std::vector<std::vector<std::string>> clauses(const std::vector<std::string>& t) {
    std::vector<std::vector<std::string>> out(1);
    auto next_content = [&](std::size_t k) {
      while (k < t.size() && (t[k] == "and" || t[k] == "then" || t[k] == "," || t[k] == "also")) ++k;
      return k < t.size() ? t[k] : std::string();
    };
    for (std::size_t k = 0; k < t.size(); ++k) {
      const std::string& w = t[k];
      if (w == ";" || w == "then") {
        out.emplace_back();
      } else if (w == "," || w == "and") {
        if (verbish(next_content(k + 1))) out.emplace_back();
        else if (out.back().empty() || out.back().back() != "and") out.back().push_back("and");
      } else {
        out.back().push_back(w);
      }
    }
    std::vector<std::vector<std::string>> kept;
    for (auto& c : out) {
      while (!c.empty() && c.front() == "and") c.erase(c.begin());
      while (!c.empty() && c.back() == "and") c.pop_back();
      if (!c.empty()) kept.push_back(c);
    }
    return kept;
  }

  static std::vector<Segment> segments(const std::vector<std::string>& w) {
    std::vector<Segment> out(1);
    for (std::size_t k = 0; k < w.size(); ++k) {
      std::string prep;
      std::size_t skip = 0;
      if (w[k] == "next" && k + 1 < w.size() && w[k + 1] == "to") prep = "near", skip = 1;
      else if (w[k] == "on" && k + 2 < w.size() && w[k + 1] == "top" && w[k + 2] == "of") prep = "on", skip = 2;
      else if (w[k] == "out" && k + 1 < w.size() && w[k + 1] == "of") prep = "from", skip = 1;
      else if (w[k] == "close" && k + 1 < w.size() && w[k + 1] == "to") prep = "near", skip = 1;
      else if (auto it = kPreps.find(w[k]); it != kPreps.end()) prep = it->second;
      if (prep.empty()) {
        out.back().words.push_back(w[k]);
      } else {
        out.push_back(Segment{prep, {}});
        k += skip;
      }
    }
    return out;
  }

  // The floors a phrase names ("second floor", "upstairs", "floor_b"), or nullopt.
  std::optional<std::vector<std::string>> floors(const std::vector<std::string>& w) const {
    const auto& fl = lex_.b.floors;
    if (fl.empty()) return std::nullopt;
    if (w.size() == 1) {
      if (w[0] == "upstairs") return std::vector<std::string>(fl.begin() + 1, fl.end());
      if (w[0] == "downstairs") return std::vector<std::string>{fl.front()};
      for (const auto& f : fl) {
        std::string low = f;
        for (auto& c : low) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (low == w[0]) return std::vector<std::string>{f};
      }
    }
    if (w.size() == 2 && (w[1] == "floor" || w[1] == "storey" || w[1] == "level")) {
      static const std::map<std::string, int> ordinal{{"first", 0}, {"ground", 0}, {"bottom", 0}, {"lower", 0}, {"second", 1}, {"third", 2}, {"fourth", 3}};
      if (w[0] == "top" || w[0] == "upper" || w[0] == "last") return std::vector<std::string>{fl.back()};
      if (auto it = ordinal.find(w[0]); it != ordinal.end() && it->second < static_cast<int>(fl.size())) return std::vector<std::string>{fl[static_cast<std::size_t>(it->second)]};
    }
    return std::nullopt;
  }

  // Grounds the head words of a phrase and its qualifiers; nullopt after recording why.
  std::optional<Denoted> ground(std::vector<std::string> w, const std::vector<Segment>& quals, std::optional<Kind> want) {
    Denoted d;
    d.text = joined(w);
    std::vector<std::string> kept;
    bool det_seen = false;
    for (const auto& x : w) {
      if (!det_seen && (x == "the" || x == "this" || x == "that")) d.det = Denoted::Det::kDefinite, det_seen = true;
      else if (!det_seen && (x == "a" || x == "an" || x == "one" || x == "any" || x == "some" || x == "another")) d.det = Denoted::Det::kIndefinite, det_seen = true;
      else if (!det_seen && (x == "all" || x == "every" || x == "each" || x == "both")) d.det = Denoted::Det::kAll, det_seen = true, d.count = x == "both" ? 2 : 0;
      else if (!det_seen && (x == "two" || x == "three")) d.det = Denoted::Det::kIndefinite, det_seen = true, d.count = x == "two" ? 2 : 3;
      else if (x == "the" || x == "of" || x == "which" || x == "that" || x == "is") continue;
      else kept.push_back(x);
    }
    w = kept;
    if (w.empty()) {
      refuse("'" + d.text + "' names nothing");
      return std::nullopt;
    }
    // Floors.
    if (auto f = floors(w)) {
      d.kind = Kind::kFloor;
      d.ids = *f;
      return d;
    }
    // Floor words anywhere ("the chair upstairs").
    std::optional<std::vector<std::string>> floor_filter;
    for (auto it = w.begin(); it != w.end();) {
      if (*it == "upstairs" || *it == "downstairs") {
        floor_filter = floors({*it});
        it = w.erase(it);
      } else {
        ++it;
      }
    }
    // The head: an id, or the longest tail of the words naming a class; the words before it are room
    // modifiers ("kitchen sink", "dining room table").
    std::vector<std::string> ids;
    std::size_t head = w.size();
    if (w.size() >= 1 && is_id(w.back())) {
      const std::string& id = w.back();
      if (lex_.b.item(id)) d.kind = Kind::kItem;
      else if (lex_.b.asset(id)) d.kind = Kind::kAsset;
      else if (lex_.b.room(id)) d.kind = Kind::kRoom;
      else {
        refuse("'" + id + "' is not a node of the scene graph (no room, asset or object has this id)");
        return std::nullopt;
      }
      ids = {id};
      head = w.size() - 1;
    } else {
      bool plural = false;
      for (std::size_t start = 0; start < w.size(); ++start) {
        std::vector<std::string> tail(w.begin() + static_cast<std::ptrdiff_t>(start), w.end());
        std::string noun;
        for (const auto& x : tail) noun += (noun.empty() ? "" : "_") + x;
        auto c = lex_.classes(noun, plural);
        if (c.empty()) continue;
        d.cls = c[0];
        head = start;
        break;
      }
      if (d.cls.empty()) {
        bool any_known = false;
        for (const auto& x : w) {
          bool pl = false;
          if (!lex_.classes(x, pl).empty()) any_known = true;
        }
        if (!any_known && w.size() == 1 && want) {
          // a plain word that is no class of this building
          unread(w[0]);
          return std::nullopt;
        }
        for (const auto& x : w) {
          bool pl = false;
          if (lex_.classes(x, pl).empty()) unread(x);
        }
        if (any_known) refuse("'" + d.text + "' does not name one thing of the building");
        return std::nullopt;
      }
      if (plural && d.det == Denoted::Det::kDefinite) d.det = Denoted::Det::kAll, d.count = 0;
      // The kind: the one asked for when the class has it, else the class's own.
      std::vector<Kind> kinds;
      for (Kind k : {Kind::kItem, Kind::kAsset, Kind::kRoom})
        if (!lex_.ids_of(d.cls, k).empty()) kinds.push_back(k);
      d.kind = want && std::find(kinds.begin(), kinds.end(), *want) != kinds.end() ? *want : kinds.front();
      ids = lex_.ids_of(d.cls, d.kind);
    }
    // Room modifiers before the head.
    std::vector<std::string> mods(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(head));
    for (std::size_t k = 0; k < mods.size();) {
      bool matched = false;
      for (std::size_t n = mods.size(); n > k && !matched; --n) {
        std::string noun;
        for (std::size_t j = k; j < n; ++j) noun += (noun.empty() ? "" : "_") + mods[j];
        bool pl = false;
        auto c = lex_.classes(noun, pl);
        if (!c.empty() && lex_.rooms.count(c[0])) {
          const auto rooms = lex_.rooms.at(c[0]);
          std::vector<std::string> keep;
          for (const auto& id : ids)
            if (std::find(rooms.begin(), rooms.end(), lex_.room_of(id)) != rooms.end()) keep.push_back(id);
          ids = keep;
          d.qualified = true;
          k = n;
          matched = true;
        } else if (const Room* r = lex_.b.room(noun)) {
          std::vector<std::string> keep;
          for (const auto& id : ids)
            if (lex_.room_of(id) == r->id) keep.push_back(id);
          ids = keep;
          d.qualified = true;
          k = n;
          matched = true;
        }
      }
      if (!matched) {
        unread(mods[k]);
        ++k;
      }
    }
    if (floor_filter) {
      std::vector<std::string> keep;
      for (const auto& id : ids)
        if (std::find(floor_filter->begin(), floor_filter->end(), lex_.floor_of(id)) != floor_filter->end()) keep.push_back(id);
      ids = keep;
      d.qualified = true;
    }
    // Qualifiers after the head.
    for (const auto& q : quals) {
      auto of = ground(q.words, {}, std::nullopt);
      if (!of) return std::nullopt;
      std::vector<std::string> keep;
      for (const auto& id : ids) {
        bool ok = false;
        for (const auto& o : of->ids) {
          const Item* i = lex_.b.item(id);
          if (of->kind == Kind::kFloor) ok = ok || lex_.floor_of(id) == o;
          else if (of->kind == Kind::kRoom) ok = ok || lex_.room_of(id) == o;
          else if (of->kind == Kind::kAsset && i) ok = ok || i->at == o;  // in, on, at, from, next to: at that asset
          else if (q.prep == "near" && i) {                               // next to an object: at the same asset
            const Item* other = lex_.b.item(o);
            ok = ok || (id != o && other && other->at == i->at);
          } else if (q.prep == "near") {                                  // an asset next to a node: in its room
            ok = ok || (id != o && lex_.room_of(id) == lex_.room_of(o));
          }
        }
        if (ok) keep.push_back(id);
      }
      if (of->kind == Kind::kItem && q.prep != "near") {
        refuse("'" + q.prep + " " + joined(q.words) + "': an object is not a place");
        return std::nullopt;
      }
      if (of->kind == Kind::kAsset && d.kind != Kind::kItem && q.prep != "near") {
        refuse("'" + d.text + " " + q.prep + " " + joined(q.words) + "': only objects are in or on assets");
        return std::nullopt;
      }
      ids = keep;
      d.qualified = true;
      d.text += " " + q.prep + " " + joined(q.words);
    }
    d.ids = ids;
    return d;
  }

  // The nodes a phrase asks for, by its determiner; "" entries stand for "any object of the class".
  std::optional<std::vector<std::string>> choose(const Denoted& d) {
    const std::string what = d.cls.empty() ? d.text : spaced(d.cls);
    if (d.ids.empty()) {
      refuse("no " + what + " matches '" + d.text + "'");
      return std::nullopt;
    }
    std::vector<std::string> sorted = d.ids;
    std::stable_sort(sorted.begin(), sorted.end(), [&](const std::string& x, const std::string& y) { return lex_.far(x) < lex_.far(y); });
    if (d.det == Denoted::Det::kDefinite) {
      if (d.ids.size() == 1) return d.ids;
      std::string c;
      for (const auto& id : d.ids) c += (c.empty() ? "" : ", ") + id + " (" + lex_.where(id) + ")";
      refuse("which " + what + "? " + std::to_string(d.ids.size()) + " match '" + d.text + "': " + c + "; say which (its id, its room or where it is)");
      return std::nullopt;
    }
    if (d.det == Denoted::Det::kAll) {
      if (d.count && static_cast<int>(d.ids.size()) != d.count) {
        refuse("'" + d.text + "': " + std::to_string(d.ids.size()) + " match, not " + std::to_string(d.count));
        return std::nullopt;
      }
      return d.ids;
    }
    if (static_cast<int>(d.ids.size()) < d.count) {
      impossible("'" + d.text + "' asks for " + std::to_string(d.count) + " and the building has only " + std::to_string(d.ids.size()));
      return std::nullopt;
    }
    // Indefinite: an open goal when nothing narrowed the class, else the nearest of the candidates.
    if (!d.qualified && d.kind == Kind::kItem && !d.cls.empty()) return std::vector<std::string>(static_cast<std::size_t>(d.count), "");
    return std::vector<std::string>(sorted.begin(), sorted.begin() + d.count);
  }

  static std::vector<std::string> strip(const std::vector<std::string>& w, const std::set<std::string>& drop) {
    std::vector<std::string> out;
    for (const auto& x : w)
      if (!drop.count(x)) out.push_back(x);
    return out;
  }

  // An asset phrase for a state goal: one asset.
  std::optional<std::string> one_asset(const std::vector<std::string>& words, const std::string& what) {
    auto segs = segments(words);
    if (segs.front().words.empty()) {
      refuse("'" + joined(words) + "' names nothing to " + what);
      return std::nullopt;
    }
    auto d = ground(segs.front().words, std::vector<Segment>(segs.begin() + 1, segs.end()), Kind::kAsset);
    if (!d) return std::nullopt;
    if (d->kind != Kind::kAsset) {
      impossible("'" + d->text + "' is " + (d->kind == Kind::kItem ? "an object" : "not an asset") + ": only assets can be asked to " + what);
      return std::nullopt;
    }
    auto ids = choose(*d);
    if (!ids) return std::nullopt;
    if (ids->size() != 1) {
      refuse("'" + d->text + "': say one asset to " + what);
      return std::nullopt;
    }
    return ids->front();
  }

  void state_goal(const std::string& asset, const std::string& state) {
    const Asset* s = lex_.b.asset(asset);
    if (state == "on" || state == "off") {
      if (s->affordance != Affordance::kSwitchable) {
        impossible(asset + " cannot be switched " + state + " (it is " + affordance_name(s->affordance) + ")");
        return;
      }
      // A later state of the same asset replaces an earlier one: the goal is the final state.
      goals_.erase(std::remove_if(goals_.begin(), goals_.end(), [&](const Goal& g) { return g.asset == asset && g.switch_to; }), goals_.end());
      goals_.push_back(Goal{"", "", asset, state == "on", std::nullopt});
    } else {
      if (s->affordance != Affordance::kOpenable) {
        impossible(asset + " cannot be " + (state == "open" ? "opened" : "closed") + " (it is " + affordance_name(s->affordance) + ")");
        return;
      }
      goals_.erase(std::remove_if(goals_.begin(), goals_.end(), [&](const Goal& g) { return g.asset == asset && g.open_to; }), goals_.end());
      goals_.push_back(Goal{"", "", asset, std::nullopt, state == "open"});
    }
  }

  void read_clause(std::vector<std::string> c) {
    const std::string text = joined(c);
    // Leading fillers and negations.
    int negations = 0;
    std::size_t k = 0;
    while (k < c.size() && (kFillers.count(c[k]) || kNegations.count(c[k]))) negations += kNegations.count(c[k++]) ? 1 : 0;
    if (k == c.size()) {
      refuse("'" + text + "' asks for nothing");
      return;
    }
    const std::string verb = c[k];
    std::vector<std::string> rest(c.begin() + static_cast<std::ptrdiff_t>(k) + 1, c.end());
    const bool action = kPlaceVerbs.count(verb) || kSwitchVerbs.count(verb) || kOnOffVerbs.count(verb) || kDoorVerbs.count(verb);
    if (action && negations % 2) {
      refuse("'" + text + "' forbids an action and asks for no state: nothing to be done");
      return;
    }
    if (kSwitchVerbs.count(verb) || (verb == "shut" && !rest.empty() && (rest.front() == "off" || rest.front() == "down"))) {
      std::string particle;
      if (!rest.empty() && (rest.front() == "on" || rest.front() == "off" || rest.front() == "up" || rest.front() == "down")) {
        particle = rest.front();
        rest.erase(rest.begin());
      } else if (!rest.empty() && (rest.back() == "on" || rest.back() == "off" || rest.back() == "up" || rest.back() == "down")) {
        particle = rest.back();
        rest.pop_back();
      }
      if (particle.empty()) {
        refuse("'" + text + "': on or off?");
        return;
      }
      if (auto a = one_asset(rest, "switch")) state_goal(*a, particle == "on" || particle == "up" ? "on" : "off");
      return;
    }
    if (auto it = kOnOffVerbs.find(verb); it != kOnOffVerbs.end()) {
      if (auto a = one_asset(rest, "switch")) state_goal(*a, it->second ? "on" : "off");
      return;
    }
    if (auto it = kDoorVerbs.find(verb); it != kDoorVerbs.end()) {
      if (!rest.empty() && (rest.back() == "up")) rest.pop_back();
      if (auto a = one_asset(rest, it->second ? "open" : "close")) state_goal(*a, it->second ? "open" : "closed");
      return;
    }
    if (kPlaceVerbs.count(verb)) {
      placement(rest, text);
      return;
    }
    // A state sentence: the last state word, the rest an asset phrase.
    std::vector<std::string> all(c.begin() + static_cast<std::ptrdiff_t>(k), c.end());
    std::size_t at = all.size();
    for (std::size_t j = all.size(); j-- > 0;)
      if (kStateWords.count(all[j])) {
        at = j;
        break;
      }
    if (at == all.size()) {
      std::vector<std::string> unknown;
      for (const auto& x : all) {
        bool pl = false;
        if (!kStateMarkers.count(x) && !kFillers.count(x) && !kPreps.count(x) && x != "the" && x != "a" && lex_.classes(x, pl).empty() && !is_id(x)) unknown.push_back(x);
      }
      for (const auto& x : unknown) unread(x);
      if (unknown.empty()) refuse("'" + text + "' asks for no action and no state");
      return;
    }
    std::string state = kStateWords.at(all[at]);
    std::vector<std::string> before(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(at));
    std::vector<std::string> after(all.begin() + static_cast<std::ptrdiff_t>(at) + 1, all.end());
    for (const auto& x : after) negations += kNegations.count(x) ? 1 : 0;
    for (const auto& x : before) negations += kNegations.count(x) ? 1 : 0;
    for (const auto& x : strip(after, kNegations)) unread(x);
    std::vector<std::string> phrase;
    for (std::size_t j = 0; j < before.size(); ++j) {  // "needs to be": that "to" is no preposition
      if (kStateMarkers.count(before[j]) || kNegations.count(before[j])) continue;
      if (before[j] == "to" && (j + 1 == before.size() || kStateMarkers.count(before[j + 1]))) continue;
      phrase.push_back(before[j]);
    }
    if (negations % 2) {
      static const std::map<std::string, std::string> other{{"on", "off"}, {"off", "on"}, {"open", "closed"}, {"closed", "open"}};
      state = other.at(state);
    }
    if (auto a = one_asset(phrase, state == "on" || state == "off" ? "switch" : "open or close")) state_goal(*a, state);
  }

  // The destination of a placement: the last segment after a destination preposition that names an
  // asset (0: none). Segments before it qualify the objects, segments after it the destination.
  std::size_t dest_index(const std::vector<Segment>& segs) const {
    for (std::size_t k = segs.size(); k-- > 1;) {
      if (!kDestPreps.count(segs[k].prep)) continue;
      std::vector<std::string> probe;  // the phrase without its floor words ("the desk downstairs")
      for (const auto& w : segs[k].words)
        if (w != "upstairs" && w != "downstairs") probe.push_back(w);
      if (probe.empty()) continue;
      if (is_id(probe.back())) {
        if (lex_.b.asset(probe.back())) return k;
        continue;
      }
      for (std::size_t start = 0; start < probe.size(); ++start) {
        std::string noun;
        for (std::size_t j = start; j < probe.size(); ++j) noun += (noun.empty() ? "" : "_") + probe[j];
        bool pl = false;
        auto c = lex_.classes(noun, pl);
        if (!c.empty()) {
          if (lex_.assets.count(c[0])) return k;
          break;
        }
      }
    }
    return 0;
  }

  // "X on A in R and Y in B": one verb, several placements; an object list without its own place
  // ("the pillow and the teddy bear to the bed") joins the next.
  void placement(const std::vector<std::string>& rest, const std::string& text) {
    std::vector<std::vector<std::string>> chunks(1);
    for (const auto& w : rest) {
      if (w == "and") chunks.emplace_back();
      else chunks.back().push_back(w);
    }
    std::vector<std::string> group;
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      if (!group.empty()) group.push_back("and");
      group.insert(group.end(), chunks[k].begin(), chunks[k].end());
      if (dest_index(segments(chunks[k])) != 0 || k + 1 == chunks.size()) {
        place_group(group, text);
        group.clear();
      }
    }
  }

  void place_group(const std::vector<std::string>& rest, const std::string& text) {
    auto segs = segments(rest);
    const std::size_t dest = dest_index(segs);
    if (dest == 0) {
      // Read every word first, so a refusal names the unread ones.
      for (std::size_t k = 1; k < segs.size(); ++k) ground(segs[k].words, {}, std::nullopt);
      refuse("'" + text + "' names no asset to put things at, on or in (a room or an object is not a place)");
      return;
    }
    std::vector<Segment> item_quals, dest_quals;
    for (std::size_t k = 1; k < segs.size(); ++k) {
      if (k == dest) continue;
      (k < dest || segs[k].prep == "from" ? item_quals : dest_quals).push_back(segs[k]);
    }
    auto place = ground(segs[dest].words, dest_quals, Kind::kAsset);
    if (!place) return;
    auto where = choose(*place);
    if (!where) return;
    if (where->size() != 1 || where->front().empty()) {
      refuse("'" + place->text + "': say one place");
      return;
    }
    // The objects: phrases joined by "and".
    std::vector<std::vector<std::string>> phrases(1);
    for (const auto& w : segs.front().words) {
      if (w == "and") phrases.emplace_back();
      else phrases.back().push_back(w);
    }
    std::size_t before = goals_.size();
    for (const auto& p : phrases) {
      if (p.empty()) continue;
      auto d = ground(p, item_quals, Kind::kItem);
      if (!d) return;
      if (d->kind != Kind::kItem) {
        impossible("'" + d->text + "' is " + (d->kind == Kind::kAsset ? "an asset: assets do not move" : "not an object that can be carried"));
        return;
      }
      auto ids = choose(*d);
      if (!ids) return;
      for (const auto& id : *ids) goals_.push_back(Goal{id, id.empty() ? d->cls : "", where->front(), std::nullopt, std::nullopt});
    }
    if (goals_.size() == before) refuse("'" + text + "' names no object to move");
  }
};

}  // namespace

Reading read_instruction(const Building& b, const std::string& instruction) { return Reader(b).read(instruction); }

}  // namespace sgflow::building
