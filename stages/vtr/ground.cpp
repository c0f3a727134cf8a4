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
    else if (ch == '-' && !clean.empty() && std::isdigit(static_cast<unsigned char>(clean.back()))) clean += " to ";  // "5-8"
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

// ---- Sets of plants and lines (issue 17 item 6): conjoined lines ("lines 2 and 3", "plant 4 in both line 1
// and line 2"), ranges ("plants 3 to 6", "between plant 7 and plant 10", "the first five plants"), steps
// ("every other", "every third", "alternate"), all ("every plant", "all of line 3") and exclusions ("except",
// "but", "excluding", "apart from", "other than", "skipping", "without", "but not"). An instruction with none
// of these goes to the clause grammar above.

bool is_word(const Token& t, std::initializer_list<const char*> words) {
  return std::any_of(words.begin(), words.end(), [&](const char* w) { return t.word == w; });
}
bool is_range_word(const Token& t) { return is_word(t, {"to", "through", "thru", "until", "till"}); }
bool is_list_joint(const Token& t) { return is_word(t, {"and", ",", "or"}); }
bool is_plant_noun(const std::vector<Token>& t, std::size_t i) {
  return noun_of(t[i].word) == Noun::kPlant && !(i + 1 < t.size() && noun_of(t[i + 1].word) == Noun::kLine);
}

// Where the exclusion starts (tokens.size(): none).
std::size_t exclusion_at(const std::vector<Token>& t) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (is_word(t[i], {"except", "excluding", "skipping", "without", "but", "omitting"})) return i;
    if (t[i].word == "apart" && i + 1 < t.size() && t[i + 1].word == "from") return i;
    if (t[i].word == "other" && i + 1 < t.size() && t[i + 1].word == "than") return i;
  }
  return t.size();
}

bool uses_sets(const std::vector<Token>& t) {
  bool plant_seen = false;
  int lines_after_plant = 0, line_nouns = 0, plant_nouns = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    line_nouns += noun_of(t[i].word) == Noun::kLine;
    plant_nouns += is_plant_noun(t, i);
  }
  if (line_nouns >= 2 && plant_nouns == 0) return true;  // "line 3 as well as line 1"
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (is_word(t[i], {"every", "all", "each", "both", "alternate", "whole", "entire", "between"})) return true;
    if (exclusion_at(t) < t.size()) return true;
    if (is_range_word(t[i]) && i > 0 && t[i - 1].number) return true;  // "plants 3 to 6"
    const Noun n = noun_of(t[i].word);
    // "lines 2 and 3", "rows 0 and 1": a noun with a list of numbers.
    if ((n == Noun::kLine || n == Noun::kRow) && i + 3 < t.size() && t[i + 1].number && is_list_joint(t[i + 2]) && t[i + 3].number) return true;
    // "the first and second lines": ordinals before a plural noun.
    if ((t[i].word == "lines" || t[i].word == "rows") && i >= 3 && t[i - 1].ordinal && t[i - 2].word == "and") return true;
    // "the first three plants": a count after first.
    if (t[i].ordinal && *t[i].ordinal == 1 && i + 2 < t.size() && t[i + 1].number && is_plant_noun(t, i + 2)) return true;
    // A plant followed by two lines with no plant between: "plant 11 in line 1 and line 2".
    if (is_plant_noun(t, i)) {
      plant_seen = true;
      lines_after_plant = 0;
    } else if (n == Noun::kLine && plant_seen && ++lines_after_plant >= 2) {
      return true;
    }
  }
  return false;
}

// What one group says: lines (by number; a line ordinal resolved), rows, and plant selectors per line.
struct PlantSelector {
  enum class Kind { kIndex, kOrdinal, kRange, kAll } kind = Kind::kIndex;
  int a = 0, b = 0;  // index, ordinal (1-based; -1 last, -2 middle), or range from..to (b = -1: to the last)
  int step = 1;
};

struct Group {
  std::vector<int> lines;  // line numbers
  std::vector<int> rows;
  std::vector<PlantSelector> plants;
  bool plant_noun = false;  // it speaks of plants
  bool all_lines = false;   // "all lines", "every line", "both lines"
  bool all_rows = false;
  bool whole = false;       // "all of line 3", "the whole of line 1": every plant when something is excluded
  std::vector<int> loose_ordinals;  // an ordinal without its noun ("every line except the first")
};

int line_number_of_ordinal(const Map& map, int o) {
  if (map.lines.empty()) return -1000;
  if (o == -1) return map.lines.back().number;
  if (o == -2) return map.lines[(map.lines.size() - 1) / 2].number;
  return map.lines.front().number + o - 1;
}

// Reads one group's tokens.
Group read_group(const std::vector<Token>& t, const Map& map) {
  Group g;
  std::vector<bool> used(t.size(), false);
  // Numbers after a noun, as a list or a range: "lines 1, 2 and 3", "plants 3 to 6", "rows 0 and 1".
  auto number_list = [&](std::size_t from, std::vector<std::pair<int, int>>& out) {
    std::size_t j = from;
    while (j < t.size() && is_filler(t[j].word) && !t[j].number && noun_of(t[j].word) == Noun::kNone) ++j;
    if (j >= t.size() || !t[j].number) return;
    while (j < t.size() && t[j].number) {
      used[j] = true;
      int a = *t[j].number, b = a;
      std::size_t k = j + 1;
      if (k < t.size() && noun_of(t[k].word) != Noun::kNone && k + 1 < t.size() && is_range_word(t[k + 1])) ++k;  // a noun before the range word
      if (k < t.size() && is_range_word(t[k])) {
        std::size_t m = k + 1;
        if (m < t.size() && noun_of(t[m].word) != Noun::kNone) ++m;  // "plant 1 to plant 4"
        if (m < t.size() && t[m].number) {
          b = *t[m].number;
          used[k] = used[m] = true;
          if (m > k + 1) used[k + 1] = true;
          k = m + 1;
        }
      }
      out.push_back({a, b});
      // continue the list over "and" / "," / "or" when a number follows (not a noun: "and plant 3 in line 2")
      if (k + 1 < t.size() && is_list_joint(t[k]) && t[k + 1].number) {
        j = k + 1;
        continue;
      }
      if (k + 2 < t.size() && is_list_joint(t[k]) && t[k + 1].word == "the" && t[k + 2].number) {
        j = k + 2;
        continue;
      }
      break;
    }
  };
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Noun n = noun_of(t[i].word);
    if (n == Noun::kNone || (n == Noun::kPlant && !is_plant_noun(t, i)) || used[i]) continue;  // used: "plant 1 to plant 4"
    used[i] = true;
    // "all / every / each / both (three) lines"
    bool all = false;
    for (std::size_t j = i; j-- > 0 && j + 3 >= i;) {
      if (is_word(t[j], {"all", "every", "each", "both"})) {
        all = !(j + 1 < t.size() && t[j + 1].word == "of" && n != Noun::kPlant && i > j + 2);  // "each of lines 1, 2 and 3" lists them
        if (t[j].word == "each" && j + 1 < t.size() && t[j + 1].word == "of") all = false;
        if (t[j].word == "both" && i + 1 < t.size() && (t[i + 1].number || t[i + 1].word == "the")) all = false;  // "both line 1 and line 2"
        used[j] = true;
        break;
      }
      if (noun_of(t[j].word) != Noun::kNone) break;
    }
    std::vector<std::pair<int, int>> numbers;
    number_list(i + 1, numbers);
    if (n == Noun::kLine) {
      for (auto [a, b] : numbers) {
        for (int k = a; k <= b; ++k) g.lines.push_back(k);
      }
      if (numbers.empty()) {
        // ordinals before: "the first and second lines", "the last line"
        std::vector<int> ords;
        for (std::size_t j = i; j-- > 0;) {
          if (t[j].ordinal && !used[j]) {
            ords.insert(ords.begin(), *t[j].ordinal);
            used[j] = true;
            continue;
          }
          if (is_word(t[j], {"and", ",", "the"})) continue;
          break;
        }
        for (int o : ords) g.lines.push_back(line_number_of_ordinal(map, o));
        if (ords.empty() && all) g.all_lines = true;
        if (ords.empty() && !all && i >= 2 && is_word(t[i - 1], {"of"}) && is_word(t[i - 2], {"all", "whole", "entire"})) g.whole = true;
      }
      if (i >= 2 && t[i - 1].word == "of" && is_word(t[i - 2], {"all", "whole", "entire"})) g.whole = true;
      if (i >= 1 && is_word(t[i - 1], {"whole", "entire"})) g.whole = true;
    } else if (n == Noun::kRow) {
      for (auto [a, b] : numbers) {
        for (int k = a; k <= b; ++k) g.rows.push_back(k);
      }
      if (numbers.empty()) {
        bool ord = false;
        for (std::size_t j = i; j-- > 0 && j + 3 >= i;) {
          if (t[j].ordinal && !used[j]) {
            const int o = *t[j].ordinal;
            g.rows.push_back(o == -1 ? (map.rows.empty() ? 0 : map.rows.back().number) : o - 1);
            used[j] = ord = true;
            break;
          }
        }
        if (!ord && all) g.all_rows = true;
      }
    } else {
      g.plant_noun = true;
      for (auto [a, b] : numbers) g.plants.push_back(a == b ? PlantSelector{PlantSelector::Kind::kIndex, a, a, 1} : PlantSelector{PlantSelector::Kind::kRange, a, b, 1});
      if (all) g.plants.push_back(PlantSelector{PlantSelector::Kind::kAll, 0, -1, 1});
      // ordinals before the noun: "the third plant", "the first five plants", "the first and last plant"
      for (std::size_t j = i; j-- > 0 && j + 4 >= i;) {
        if (t[j].number && !used[j] && j >= 1 && t[j - 1].ordinal && *t[j - 1].ordinal == 1) {  // "the first five plants"
          g.plants.push_back(PlantSelector{PlantSelector::Kind::kRange, 0, *t[j].number - 1, 1});
          used[j] = used[j - 1] = true;
          break;
        }
        if (t[j].ordinal && !used[j] && !(j >= 1 && t[j - 1].word == "every")) {
          g.plants.push_back(PlantSelector{PlantSelector::Kind::kOrdinal, *t[j].ordinal, 0, 1});
          used[j] = true;
          continue;
        }
        if (noun_of(t[j].word) != Noun::kNone) break;
      }
    }
  }
  // "between plant 7 and plant 10", "between plants 2 and 10"; "from plant 3", "starting at plant 1"
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i].word == "between") {
      std::vector<int> nums;
      for (std::size_t j = i + 1; j < t.size() && nums.size() < 2; ++j) {
        if (t[j].number) nums.push_back(*t[j].number);
        else if (!is_word(t[j], {"plant", "plants", "and", "the"})) break;
      }
      if (nums.size() == 2) {
        // the list reader took them as two plants: make them one range
        g.plants.erase(std::remove_if(g.plants.begin(), g.plants.end(), [&](const PlantSelector& p) {
                         return p.kind == PlantSelector::Kind::kIndex && (p.a == nums[0] || p.a == nums[1]);
                       }), g.plants.end());
        g.plants.push_back(PlantSelector{PlantSelector::Kind::kRange, std::min(nums[0], nums[1]), std::max(nums[0], nums[1]), 1});
      }
    }
    if ((t[i].word == "starting" || t[i].word == "from") && i + 1 < t.size()) {
      std::size_t j = i + 1;
      while (j < t.size() && is_word(t[j], {"at", "with", "plant", "the"})) ++j;
      if (j < t.size() && t[j].number) {
        const int a = *t[j].number;
        const bool ranged = std::any_of(g.plants.begin(), g.plants.end(), [&](const PlantSelector& p) { return p.kind == PlantSelector::Kind::kRange && p.a == a; });
        if (!ranged) {
          g.plants.erase(std::remove_if(g.plants.begin(), g.plants.end(), [&](const PlantSelector& p) {
                           return (p.kind == PlantSelector::Kind::kIndex && p.a == a) || p.kind == PlantSelector::Kind::kAll;
                         }), g.plants.end());
          g.plants.push_back(PlantSelector{PlantSelector::Kind::kRange, a, -1, 1});
        }
      }
    }
  }
  // A range or list says which plants: "every other plant among plants 0 to 6" steps over the range.
  if (std::any_of(g.plants.begin(), g.plants.end(), [](const PlantSelector& p) { return p.kind == PlantSelector::Kind::kRange; })) {
    g.plants.erase(std::remove_if(g.plants.begin(), g.plants.end(), [](const PlantSelector& p) { return p.kind == PlantSelector::Kind::kAll; }), g.plants.end());
  }
  // "every other / second / third / 4th plant", "alternate plants": a step over the plants selected (all when none)
  int step = 1;
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    if (t[i].word == "every" && t[i + 1].word == "other") step = 2;
    else if (t[i].word == "every" && t[i + 1].ordinal && *t[i + 1].ordinal >= 2) step = *t[i + 1].ordinal;
    else if (t[i].word == "every" && t[i + 1].number && *t[i + 1].number >= 2) step = *t[i + 1].number;
  }
  for (const auto& tok : t) {
    if (tok.word == "alternate" || tok.word == "alternating") step = 2;
  }
  if (step > 1) {
    g.plants.erase(std::remove_if(g.plants.begin(), g.plants.end(), [](const PlantSelector& p) {
                     return p.kind == PlantSelector::Kind::kOrdinal && p.a >= 2;  // "every third": not the third plant
                   }), g.plants.end());
    bool ranged = false;
    for (auto& p : g.plants) {
      if (p.kind == PlantSelector::Kind::kRange || p.kind == PlantSelector::Kind::kAll) {
        p.step = step;
        ranged = true;
      }
    }
    if (!ranged) {
      g.plants.clear();  // "every 4th plant": the number is the step
      g.plants.push_back(PlantSelector{PlantSelector::Kind::kAll, 0, -1, step});
    }
  }
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i].ordinal && !used[i] && !(i >= 1 && t[i - 1].word == "every")) g.loose_ordinals.push_back(*t[i].ordinal);
  }
  return g;
}

// Splits the main part into groups: a conjunction followed by a plant starts a new group once the
// current one has a line ("plants 2 to 4 in line 1 and plants 6 to 8 in line 2").
std::vector<std::vector<Token>> split_groups(const std::vector<Token>& t) {
  std::vector<std::vector<Token>> out(1);
  bool has_line = false;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (has_line && is_word(t[i], {"and", ",", "then", "plus", "followed", "after", "afterwards", "next"})) {
      std::size_t j = i + 1;
      while (j < t.size() && is_word(t[j], {"the", "a", "then", "by", "also", "and", ","})) ++j;
      if (j < t.size() && t[j].ordinal && j + 1 < t.size()) ++j;
      const bool elliptic = t[j - (j > i + 1 && t[j - 1].ordinal ? 1 : 0)].ordinal && j < t.size() && is_word(t[j], {"of", "in", "on"});  // "and the 9th of line 3"
      if (j < t.size() && (is_plant_noun(t, j) || t[j].word == "every" || elliptic)) {
        out.emplace_back();
        has_line = false;
        continue;
      }
    }
    if (noun_of(t[i].word) == Noun::kLine) has_line = true;
    out.back().push_back(t[i]);
  }
  return out;
}

std::optional<Grounding> ground_sets(const std::vector<Token>& tokens, const Map& map) {
  if (!uses_sets(tokens)) return std::nullopt;
  Grounding g;
  auto fail = [&](std::string why) {
    Grounding f;
    f.status = std::move(why);
    return f;
  };
  const std::size_t x = exclusion_at(tokens);
  const std::vector<Token> main_part(tokens.begin(), tokens.begin() + static_cast<std::ptrdiff_t>(x));
  const std::vector<Token> excluded(tokens.begin() + static_cast<std::ptrdiff_t>(std::min(x + 1, tokens.size())), tokens.end());
  const Group ex = read_group(excluded, map);
  const auto groups = split_groups(main_part);
  std::vector<Group> read;
  for (const auto& part : groups) read.push_back(read_group(part, map));
  // A group with plants but no line takes the next group's lines, else the previous one's.
  for (std::size_t i = 0; i < read.size(); ++i) {
    if (!read[i].plants.empty() && read[i].lines.empty() && !read[i].all_lines) {
      for (std::size_t j : {i + 1, i - 1}) {
        if (j < read.size() && (!read[j].lines.empty() || read[j].all_lines)) {
          read[i].lines = read[j].lines;
          read[i].all_lines = read[j].all_lines;
          break;
        }
      }
    }
  }
  // "the 4th plant of line 2 and the 9th of line 3": an ordinal without its noun after plants is a plant.
  for (std::size_t i = 1; i < read.size(); ++i) {
    if (!read[i].plant_noun && read[i].plants.empty() && !read[i].loose_ordinals.empty() && read[i - 1].plant_noun) {
      for (int o : read[i].loose_ordinals) read[i].plants.push_back(PlantSelector{PlantSelector::Kind::kOrdinal, o, 0, 1});
      read[i].loose_ordinals.clear();
      read[i].plant_noun = true;
    }
  }
  bool any = false;
  auto line_exists = [&](int ln) -> std::optional<Grounding> {
    if (map.line(ln) == nullptr) return fail("there is no Line " + std::to_string(ln) + " (the farm's lines are 1 to " + std::to_string(map.lines.size()) + ")");
    return std::nullopt;
  };
  for (auto& grp : read) {
    std::vector<int> lines = grp.lines;
    if (grp.all_lines) {
      lines.clear();
      for (const auto& l : map.lines) lines.push_back(l.number);
    }
    const bool plants_asked = !grp.plants.empty() || (grp.whole && (!ex.plants.empty()));
    if ((!grp.rows.empty() || grp.all_rows) && (plants_asked || !ex.plants.empty())) return fail("a row has two planting lines: say which line the plant is in");
    if (plants_asked) {
      if (lines.empty()) return fail("which line? the instruction names a plant but no planting line");
      std::vector<PlantSelector> sel = grp.plants;
      if (sel.empty()) sel.push_back(PlantSelector{PlantSelector::Kind::kAll, 0, -1, 1});
      for (int ln : lines) {
        if (auto f = line_exists(ln)) return f;
        const Line* l = map.line(ln);
        const int count = static_cast<int>(l->plants.size());
        auto check = [&](int i) -> std::optional<Grounding> {
          if (i < 0 || i >= count) return fail("Line " + std::to_string(ln) + " has no Plant " + std::to_string(i) + " (its plants are 0 to " + std::to_string(count - 1) + ")");
          return std::nullopt;
        };
        auto ordinal_index = [&](int o) { return o == -1 ? count - 1 : o == -2 ? (count - 1) / 2 : o - 1; };
        std::vector<int> left_out;
        for (const auto& p : ex.plants) {
          if (p.kind == PlantSelector::Kind::kIndex) left_out.push_back(p.a);
          if (p.kind == PlantSelector::Kind::kOrdinal) left_out.push_back(ordinal_index(p.a));
          if (p.kind == PlantSelector::Kind::kRange) {
            for (int i = p.a; i <= (p.b < 0 ? count - 1 : p.b); ++i) left_out.push_back(i);
          }
        }
        for (int o : ex.loose_ordinals) left_out.push_back(ordinal_index(o));  // "except the first"
        auto take = [&](int i) {
          if (std::find(left_out.begin(), left_out.end(), i) != left_out.end()) return;
          g.keyframes.push_back(map.plants[l->plants[i]].keyframe);
          g.targets.push_back(plant_label(map, l->plants[i]));
        };
        for (const auto& p : sel) {
          if (p.kind == PlantSelector::Kind::kIndex || p.kind == PlantSelector::Kind::kOrdinal) {
            const int i = p.kind == PlantSelector::Kind::kIndex ? p.a : ordinal_index(p.a);
            if (auto f = check(i)) return f;
            take(i);
          } else {
            const int from = p.kind == PlantSelector::Kind::kAll ? 0 : p.a;
            const int to = p.b < 0 ? count - 1 : p.b;
            if (auto f = check(from)) return f;
            if (auto f = check(to)) return f;
            for (int i = from; i <= to; i += p.step) take(i);
          }
        }
      }
      any = true;
      continue;
    }
    if (!lines.empty()) {
      std::vector<int> out_lines = ex.lines;
      for (int o : ex.loose_ordinals) out_lines.push_back(line_number_of_ordinal(map, o));
      for (int ln : lines) {
        if (auto f = line_exists(ln)) return f;
        if (std::find(out_lines.begin(), out_lines.end(), ln) != out_lines.end()) continue;
        const Line* l = map.line(ln);
        if (l->plants.empty()) return fail("Line " + std::to_string(ln) + " has no plants");
        g.keyframes.push_back(map.plants[l->plants.front()].keyframe);
        g.targets.push_back("start of Line " + std::to_string(ln));
        g.keyframes.push_back(map.plants[l->plants.back()].keyframe);
        g.targets.push_back("end of Line " + std::to_string(ln));
      }
      any = true;
    }
    std::vector<int> rows = grp.rows;
    if (grp.all_rows) {
      rows.clear();
      for (const auto& r : map.rows) rows.push_back(r.number);
    }
    for (int rn : rows) {
      const Row* r = map.row(rn);
      if (r == nullptr) return fail("there is no Row " + std::to_string(rn) + " (the farm's rows are 0 to " + std::to_string(map.rows.size() - 1) + ")");
      if (r->keyframes.empty()) return fail("Row " + std::to_string(rn) + " was never driven: no keyframe lies in it");
      g.keyframes.push_back(r->keyframes.front());
      g.targets.push_back("start of Row " + std::to_string(rn));
      g.keyframes.push_back(r->keyframes.back());
      g.targets.push_back("end of Row " + std::to_string(rn));
      any = true;
    }
    if (grp.plant_noun && grp.plants.empty() && !grp.whole && lines.empty()) return fail("which line? the instruction names a plant but no planting line");
  }
  if (!any) return fail("the instruction names no plant, planting line or row of the farm");
  if (g.keyframes.empty()) return fail("nothing is left after the exclusion");
  g.ok = true;
  return g;
}

}  // namespace

Grounding ground(const std::string& instruction, const Map& map) {
  const auto tokens = tokenize(instruction);
  if (auto sets = ground_sets(tokens, map)) return *sets;
  Grounding g;
  const auto clauses = parse_clauses(tokens);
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
