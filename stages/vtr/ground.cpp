#include "ground.hpp"


#include <algorithm>
#include <cctype>
#include <map>
#include <optional>
#include <sstream>

namespace sgflow::vtr {

namespace {

enum class Noun { kNone, kPlant, kLine, kRow };

struct Token {
  std::string word;
  std::optional<int> number;   // "4", "four"
  std::optional<int> ordinal;  // "fourth", "4th" (1-based); -1 last, -2 middle
};

std::vector<Token> tokenize(const std::string& text) {
  static const std::map<std::string, int> cardinals = {
      {"zero", 0}, {"one", 1}, {"two", 2}, {"three", 3}, {"four", 4}, {"five", 5}, {"six", 6}, {"seven", 7}, {"eight", 8},
      {"nine", 9}, {"ten", 10}, {"eleven", 11}, {"twelve", 12}, {"thirteen", 13}, {"fourteen", 14}, {"fifteen", 15},
      {"sixteen", 16}, {"seventeen", 17}, {"eighteen", 18}, {"nineteen", 19}, {"twenty", 20}};
  static const std::map<std::string, int> ordinals = {
      {"first", 1}, {"second", 2}, {"third", 3}, {"fourth", 4}, {"fifth", 5}, {"sixth", 6}, {"seventh", 7}, {"eighth", 8},
      {"ninth", 9}, {"tenth", 10}, {"eleventh", 11}, {"twelfth", 12}, {"thirteenth", 13}, {"fourteenth", 14}, {"fifteenth", 15},
      {"sixteenth", 16}, {"seventeenth", 17}, {"eighteenth", 18}, {"nineteenth", 19}, {"twentieth", 20},
      {"last", -1}, {"final", -1}, {"end", -1}, {"middle", -2}, {"centre", -2}, {"center", -2}, {"central", -2},
      {"beginning", 1}, {"start", 1}, {"initial", 1}, {"opening", 1}};
  std::string clean;
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c)) clean += static_cast<char>(std::tolower(c));
    else if (ch == ',' || ch == ';' || ch == '.') clean += " , ";
    else if (ch == '#') clean += " number ";
    else clean += ' ';
  }
  std::istringstream in(clean);
  std::vector<Token> out;
  for (std::string w; in >> w;) {
    Token t{w, std::nullopt, std::nullopt};
    if (std::all_of(w.begin(), w.end(), ::isdigit) && w.size() < 6) t.number = std::stoi(w);
    else if (auto c = cardinals.find(w); c != cardinals.end()) t.number = c->second;
    else if (auto o = ordinals.find(w); o != ordinals.end()) t.ordinal = o->second;
    else if (w.size() > 2 && std::isdigit(static_cast<unsigned char>(w[0]))) {
      const std::string suffix = w.substr(w.size() - 2);
      const std::string digits = w.substr(0, w.size() - 2);
      if ((suffix == "st" || suffix == "nd" || suffix == "rd" || suffix == "th") && std::all_of(digits.begin(), digits.end(), ::isdigit) && !digits.empty()) {
        t.ordinal = std::stoi(digits);
      }
    }
    out.push_back(t);
  }
  return out;
}

Noun noun_of(const std::string& w) {
  static const std::map<std::string, Noun> nouns = {
      {"plant", Noun::kPlant}, {"plants", Noun::kPlant}, {"crop", Noun::kPlant}, {"bush", Noun::kPlant}, {"lettuce", Noun::kPlant},
      {"seedling", Noun::kPlant}, {"specimen", Noun::kPlant}, {"line", Noun::kLine}, {"lines", Noun::kLine}, {"row", Noun::kRow},
      {"rows", Noun::kRow}, {"corridor", Noun::kRow}, {"lane", Noun::kRow}, {"aisle", Noun::kRow}};
  auto it = nouns.find(w);
  return it == nouns.end() ? Noun::kNone : it->second;
}

bool is_filler(const std::string& w) {
  static const char* fillers[] = {"the", "a", "an", "of", "in", "on", "at", "from", "for", "number", "no", "nr", "num", "planting", "crop",
                                  "which", "that", "is", "plant", "tomato", "strawberry", "berry", "one"};
  return std::find_if(std::begin(fillers), std::end(fillers), [&](const char* f) { return w == f; }) != std::end(fillers);
}

// One mention: a noun with the number or ordinal that goes with it.
struct Mention {
  Noun noun = Noun::kNone;
  std::optional<int> number;
  std::optional<int> ordinal;
  std::size_t at = 0;
};

struct Clause {
  std::vector<Mention> mentions;
  std::optional<int> loose_ordinal;  // "the first and last plant": an ordinal whose noun comes later
  std::optional<int> loose_number;   // "plants 2 and 6 in line 3": a number whose noun came before
  std::optional<int> following;      // "and the 3 rows following it"
};

std::vector<Clause> parse_clauses(const std::vector<Token>& tokens) {
  std::vector<std::vector<Token>> parts(1);
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    const auto& w = tokens[i].word;
    if (w == "and" || w == "then" || w == "," || w == "also" || w == "followed" || w == "plus" || w == "afterwards" || w == "after") {
      if (!parts.back().empty()) parts.emplace_back();
      continue;
    }
    parts.back().push_back(tokens[i]);
  }
  std::vector<Clause> clauses;
  for (const auto& part : parts) {
    Clause c;
    std::vector<bool> used(part.size(), false);
    for (std::size_t i = 0; i < part.size(); ++i) {
      const Noun n = noun_of(part[i].word);
      if (n == Noun::kNone) continue;
      // "crop line", "plant line", "planting line": a line, not a plant.
      if (n == Noun::kPlant && i + 1 < part.size() && noun_of(part[i + 1].word) == Noun::kLine) continue;
      Mention m;
      m.noun = n;
      m.at = i;
      // A number after the noun ("plant 4", "plant number 4", "line two").
      for (std::size_t j = i + 1; j < part.size() && j <= i + 3; ++j) {
        if (part[j].number && !used[j]) {
          m.number = part[j].number;
          used[j] = true;
          break;
        }
        if (!is_filler(part[j].word)) break;
      }
      // An ordinal before it ("the third plant", "the last plant", "the 2nd line").
      if (!m.number) {
        for (std::size_t j = i; j-- > 0 && j + 4 >= i;) {
          if (part[j].ordinal && !used[j]) {
            m.ordinal = part[j].ordinal;
            used[j] = true;
            break;
          }
          if (part[j].number && !used[j] && j + 1 == i) break;  // "3 rows": a count, below
          if (noun_of(part[j].word) != Noun::kNone) break;
        }
      }
      // "at the end of line 3", "the start of line 2": an ordinal after the noun's preposition.
      if (!m.number && !m.ordinal && n == Noun::kPlant) {
        for (std::size_t j = i + 1; j < part.size() && j <= i + 3; ++j) {
          if (part[j].ordinal && !used[j]) {
            m.ordinal = part[j].ordinal;
            used[j] = true;
            break;
          }
        }
      }
      c.mentions.push_back(m);
    }
    // "the 3 rows following it", "the next 2 rows"
    for (std::size_t i = 0; i + 1 < part.size(); ++i) {
      if (part[i].number && noun_of(part[i + 1].word) == Noun::kRow) {
        const bool after = std::any_of(part.begin(), part.end(), [](const Token& t) {
          return t.word == "following" || t.word == "next" || t.word == "subsequent" || t.word == "beyond";
        });
        if (after) {
          c.following = part[i].number;
          c.mentions.erase(std::remove_if(c.mentions.begin(), c.mentions.end(), [&](const Mention& m) { return m.at == i + 1; }), c.mentions.end());
        }
      }
    }
    const bool has_plant = std::any_of(c.mentions.begin(), c.mentions.end(), [](const Mention& m) { return m.noun == Noun::kPlant; });
    for (std::size_t i = 0; i < part.size(); ++i) {
      if (part[i].ordinal && !used[i] && c.mentions.empty()) c.loose_ordinal = part[i].ordinal;
      if (part[i].number && !used[i] && !has_plant && !c.loose_number && !c.following) c.loose_number = part[i].number;
    }
    clauses.push_back(c);
  }
  return clauses;
}

std::string plant_label(const Map& map, int plant) {
  return "Plant " + std::to_string(map.plants[plant].number) + " Keyframe " + std::to_string(map.plants[plant].keyframe);
}

}  // namespace

Grounding ground(const std::string& instruction, const Map& map) {
  Grounding g;
  const auto clauses = parse_clauses(tokenize(instruction));
  auto fail = [&](std::string why) {
    g = Grounding{};
    g.ok = false;
    g.status = std::move(why);
    return g;
  };
  // The line a clause names, else the nearest clause's (later first: "plant 1 and plant 3 in line 2").
  auto line_of = [&](std::size_t ci) -> std::optional<Mention> {
    for (std::size_t d = 0; d < clauses.size(); ++d) {
      for (std::size_t cj : {ci + d, ci - d}) {
        if (cj >= clauses.size()) continue;
        for (const auto& m : clauses[cj].mentions) {
          if (m.noun == Noun::kLine) return m;
        }
      }
    }
    return std::nullopt;
  };
  auto resolve_line = [&](const Mention& m) -> std::optional<int> {
    if (m.number) return *m.number;
    if (!m.ordinal) return std::nullopt;
    if (map.lines.empty()) return std::nullopt;
    if (*m.ordinal == -1) return map.lines.back().number;
    if (*m.ordinal == -2) return map.lines[(map.lines.size() - 1) / 2].number;
    return map.lines.front().number + *m.ordinal - 1;
  };
  auto resolve_row = [&](const Mention& m) -> std::optional<int> {
    if (m.number) return *m.number;
    if (!m.ordinal || map.rows.empty()) return std::nullopt;
    if (*m.ordinal == -1) return map.rows.back().number;
    if (*m.ordinal == -2) return map.rows[(map.rows.size() - 1) / 2].number;
    return *m.ordinal - 1;
  };
  auto add = [&](int keyframe, std::string label) {
    g.keyframes.push_back(keyframe);
    g.targets.push_back(std::move(label));
  };
  // A clause that only names a line lends it to a neighbouring plant that has none ("drive to line 3,
  // plant 2"); a bare number after a plant is another plant ("plants 2 and 6 in line 3").
  auto plant_of = [](const Clause& c) -> const Mention* {
    for (const auto& m : c.mentions) {
      if (m.noun == Noun::kPlant) return &m;
    }
    return nullptr;
  };
  auto line_in = [](const Clause& c) -> const Mention* {
    for (const auto& m : c.mentions) {
      if (m.noun == Noun::kLine) return &m;
    }
    return nullptr;
  };
  std::vector<bool> lent(clauses.size(), false), continues(clauses.size(), false);
  for (std::size_t ci = 0; ci < clauses.size(); ++ci) {
    if (plant_of(clauses[ci]) == nullptr && line_in(clauses[ci]) != nullptr && clauses[ci].loose_number && ci > 0 &&
        (plant_of(clauses[ci - 1]) != nullptr || continues[ci - 1])) {
      continues[ci] = true;
    }
  }
  for (std::size_t ci = 0; ci < clauses.size(); ++ci) {
    if ((plant_of(clauses[ci]) == nullptr && !continues[ci]) || line_in(clauses[ci]) != nullptr) continue;
    for (std::size_t cj : {ci + 1, ci - 1}) {
      if (cj < clauses.size() && plant_of(clauses[cj]) == nullptr && !continues[cj] && line_in(clauses[cj]) != nullptr) {
        lent[cj] = true;
        break;
      }
    }
  }
  int pending = 0;  // a loose ordinal waiting for its noun (0: none)
  std::optional<int> last_row;
  bool any = false;
  for (std::size_t ci = 0; ci < clauses.size(); ++ci) {
    const Clause& c = clauses[ci];
    if (c.loose_ordinal && c.mentions.empty()) {
      pending = *c.loose_ordinal;
      continue;
    }
    if (c.following) {
      if (!last_row) return fail("'the " + std::to_string(*c.following) + " rows following it' follows no row");
      for (int k = 1; k <= *c.following; ++k) {
        const Row* r = map.row(*last_row + k);
        if (r == nullptr) return fail("there is no Row " + std::to_string(*last_row + k) + " (the farm's rows are 0 to " + std::to_string(map.rows.size() - 1) + ")");
        if (r->keyframes.empty()) return fail("Row " + std::to_string(r->number) + " was never driven: no keyframe lies in it");
        add(r->keyframes.front(), "start of Row " + std::to_string(r->number));
        add(r->keyframes.back(), "end of Row " + std::to_string(r->number));
      }
      last_row = *last_row + *c.following;
      any = true;
    }
    const Mention* plant = nullptr;
    const Mention* line = nullptr;
    const Mention* row = nullptr;
    for (const auto& m : c.mentions) {
      if (m.noun == Noun::kPlant && plant == nullptr) plant = &m;
      if (m.noun == Noun::kLine && line == nullptr) line = &m;
      if (m.noun == Noun::kRow && row == nullptr) row = &m;
    }
    Mention continued;
    if (continues[ci]) {
      continued.noun = Noun::kPlant;
      continued.number = c.loose_number;
      plant = &continued;
    }
    if (lent[ci]) continue;  // its line belongs to the neighbouring plant
    if (plant != nullptr) {
      any = true;
      std::optional<Mention> lm = line ? std::optional<Mention>(*line) : line_of(ci);
      if (!lm) {
        if (row != nullptr) return fail("a row has two planting lines: say which line the plant is in");
        return fail("which line? the instruction names a plant but no planting line");
      }
      const auto ln = resolve_line(*lm);
      if (!ln) return fail("which line? the line has no number");
      const Line* l = map.line(*ln);
      if (l == nullptr) {
        return fail("there is no Line " + std::to_string(*ln) + " (the farm's lines are 1 to " + std::to_string(map.lines.size()) + ")");
      }
      std::vector<int> ordinals;
      if (pending != 0 && !plant->number) ordinals.push_back(pending);  // "the first and last plant of line 2"
      pending = 0;
      if (plant->ordinal) ordinals.push_back(*plant->ordinal);
      if (plant->number) {
        const int n = *plant->number;
        if (n < 0 || n >= static_cast<int>(l->plants.size())) {
          return fail("Line " + std::to_string(*ln) + " has no Plant " + std::to_string(n) + " (its plants are 0 to " + std::to_string(l->plants.size() - 1) + ")");
        }
        add(map.plants[l->plants[n]].keyframe, plant_label(map, l->plants[n]));
      } else if (ordinals.empty()) {
        return fail("which plant of Line " + std::to_string(*ln) + "? give its number or first, middle, last");
      }
      for (int o : ordinals) {
        const int count = static_cast<int>(l->plants.size());
        const int index = o == -1 ? count - 1 : o == -2 ? (count - 1) / 2 : o - 1;
        if (index < 0 || index >= count) {
          return fail("Line " + std::to_string(*ln) + " has only " + std::to_string(count) + " plants");
        }
        add(map.plants[l->plants[index]].keyframe, plant_label(map, l->plants[index]));
      }
      continue;
    }
    if (line != nullptr) {
      any = true;
      const auto ln = resolve_line(*line);
      const Line* l = ln ? map.line(*ln) : nullptr;
      if (!ln) return fail("which line? give its number");
      if (l == nullptr) return fail("there is no Line " + std::to_string(*ln) + " (the farm's lines are 1 to " + std::to_string(map.lines.size()) + ")");
      if (l->plants.empty()) return fail("Line " + std::to_string(*ln) + " has no plants");
      add(map.plants[l->plants.front()].keyframe, "start of Line " + std::to_string(*ln));
      add(map.plants[l->plants.back()].keyframe, "end of Line " + std::to_string(*ln));
      continue;
    }
    if (row != nullptr) {
      any = true;
      const auto rn = resolve_row(*row);
      if (!rn) return fail("which row? give its number");
      const Row* r = map.row(*rn);
      if (r == nullptr) return fail("there is no Row " + std::to_string(*rn) + " (the farm's rows are 0 to " + std::to_string(map.rows.size() - 1) + ")");
      if (r->keyframes.empty()) return fail("Row " + std::to_string(*rn) + " was never driven: no keyframe lies in it");
      add(r->keyframes.front(), "start of Row " + std::to_string(*rn));
      add(r->keyframes.back(), "end of Row " + std::to_string(*rn));
      last_row = *rn;
    }
  }
  if (!any) return fail("the instruction names no plant, planting line or row of the farm");
  g.ok = true;
  g.status = "ok";
  return g;
}

std::string grounding_prompt(const std::string& instruction, const Map& map) {
  return "Agent Role: You are a robot with spatial reasoning within a farm and you are tasked to inspect plants, lines and rows within a "
         "farm. You must break down the task into relevant sub-tasks before identifying the relevant key-frames which are linked to the "
         "plants, lines and rows in question. Answer with one line, 'Keyframe a,b,...' in the order of the instruction, or "
         "'FAIL: reason' when the instruction cannot be carried out in this farm.\n"
         "Instruction: " + instruction + "\nScene Graph: " + map.text + "\nAnswer:";
}

Grounding parse_grounding_answer(const std::string& answer, const Map& map) {
  Grounding g;
  const auto fail_at = answer.find("FAIL");
  if (fail_at != std::string::npos) {
    g.status = "the model refused: " + answer.substr(fail_at);
    return g;
  }
  const auto at = answer.find("Keyframe");
  if (at == std::string::npos) {
    g.status = "the answer names no keyframe: '" + answer.substr(0, 200) + "'";
    return g;
  }
  std::string rest = answer.substr(at + 8);
  for (char& c : rest) {
    if (c == ',' || c == ';') c = ' ';
  }
  std::istringstream in(rest);
  for (std::string w; in >> w;) {
    if (w == "Keyframe" || w == "and") continue;
    if (!std::all_of(w.begin(), w.end(), ::isdigit) || w.size() > 6) break;
    const int k = std::stoi(w);
    if (k < 0 || k >= map.privileged) {
      g = Grounding{};
      g.status = "the answer names Keyframe " + w + ", which the map does not have (0 to " + std::to_string(map.privileged - 1) + ")";
      return g;
    }
    g.keyframes.push_back(k);
    g.targets.push_back("Keyframe " + w);
  }
  if (g.keyframes.empty()) {
    g.status = "the answer names no keyframe: '" + answer.substr(0, 200) + "'";
    return g;
  }
  g.ok = true;
  return g;
}

Grounding ground_llm(const std::string& instruction, const Map& map, const LlmEndpoint& endpoint) {
  const llm::Reply reply = llm::chat(endpoint, {{"user", grounding_prompt(instruction, map)}});
  const std::string& error = reply.error;
  if (!error.empty()) {
    Grounding g;
    g.status = "the LLM endpoint failed: " + error;
    return g;
  }
  return parse_grounding_answer(reply.text, map);
}

}  // namespace sgflow::vtr
