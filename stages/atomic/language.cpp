// The language front end of the atomic-action planner: an instruction into tasks (atomic.hpp). Words
// are first mapped onto a small lexicon (synonyms onto one word, courtesy words dropped); a word outside
// it refuses the instruction, naming it. The instruction is then cut into clauses ("and" before a verb,
// "then", commas, "but" before a verb), and each clause is read by its verb, or as a state sentence
// ("the cup should be full"), with its negation. Nothing here knows the scene: whether the objects are
// there is the planner's question.
#include "atomic.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <sstream>

namespace sgflow::atomic {

namespace {

// Synonyms onto the lexicon's words. Objects are the catalogue's classes (atomic.hpp), one per class.
const std::map<std::string, std::string>& synonyms() {
  static const std::map<std::string, std::string> m = {
      // objects
      {"banana", "banana"}, {"bananas", "banana"}, {"apple", "apple"}, {"apples", "apple"}, {"orange", "orange"},
      {"oranges", "orange"}, {"pear", "pear"}, {"pears", "pear"}, {"lime", "lime"}, {"limes", "lime"},
      {"plate", "plate"}, {"dish", "plate"}, {"saucer", "plate"}, {"bowl", "bowl"}, {"cup", "cup"}, {"mug", "cup"},
      {"kettle", "kettle"}, {"jug", "kettle"}, {"teapot", "kettle"}, {"sponge", "sponge"}, {"scrubber", "sponge"},
      {"lid", "lid"}, {"cover", "lid"}, {"table", "table"}, {"desk", "table"}, {"desktop", "table"},
      {"tabletop", "table"}, {"counter", "table"}, {"worktop", "table"}, {"basin", "basin"}, {"sink", "basin"},
      {"water", "water"},
      // kinds and colours
      {"fruit", "fruit"}, {"fruits", "fruit"}, {"ones", "fruit"}, {"green", "green"}, {"red", "red"}, {"yellow", "yellow"},
      {"all", "all"}, {"every", "all"}, {"each", "all"}, {"both", "all"}, {"everything", "all"},
      {"except", "except"}, {"besides", "except"}, {"excluding", "except"}, {"but", "but"},
      // verbs
      {"put", "put"}, {"place", "put"}, {"set", "put"}, {"move", "put"}, {"lay", "put"}, {"transfer", "put"},
      {"carry", "put"}, {"return", "put"}, {"drop", "put"}, {"stick", "put"},
      {"take", "take"}, {"remove", "take"}, {"lift", "take"}, {"get", "get"}, {"fetch", "get"}, {"bring", "get"},
      {"wash", "wash"}, {"clean", "wash"}, {"rinse", "wash"}, {"scrub", "wash"}, {"cleanse", "wash"},
      {"fill", "fill"}, {"refill", "fill"}, {"pour", "pour"}, {"point", "pour"},  // paper 003 writes "point water into kettle"
      {"empty", "empty"}, {"drain", "empty"},
      {"organize", "organize"}, {"organise", "organize"}, {"tidy", "organize"}, {"sort", "organize"},
      {"clear", "organize"}, {"arrange", "organize"}, {"declutter", "organize"}, {"neaten", "organize"},
      {"leave", "keep"}, {"keep", "keep"}, {"touch", "touch"}, {"make", "make"}, {"do", "do"}, {"nothing", "nothing"},
      // states
      {"washed", "clean"}, {"dirty", "dirty"}, {"unwashed", "dirty"}, {"full", "full"}, {"filled", "full"},
      {"washing", "clean"}, {"emptied", "empty"}, {"alone", "alone"}, {"where", "where"}, {"down", "down"},
      {"should", "modal"}, {"must", "modal"}, {"need", "modal"}, {"needs", "modal"}, {"ought", "modal"},
      {"want", "modal"}, {"wants", "modal"}, {"like", "modal"}, {"ensure", "modal"}, {"sure", "modal"},
      {"has", "have"}, {"have", "have"}, {"hold", "have"}, {"holds", "have"}, {"contain", "have"}, {"contains", "have"},
      {"be", "be"}, {"is", "is"}, {"are", "is"}, {"stay", "be"}, {"stays", "be"}, {"remain", "be"}, {"remains", "be"},
      {"end", "be"}, {"ends", "be"}, {"sit", "be"}, {"sits", "be"}, {"sitting", "be"}, {"stand", "be"}, {"stands", "be"},
      {"standing", "be"}, {"lie", "be"}, {"lies", "be"}, {"lying", "be"}, {"go", "be"}, {"goes", "be"}, {"belong", "be"},
      {"belongs", "be"}, {"give", "give"}, {"away", "away"},
      // prepositions and joints
      {"on", "on"}, {"onto", "on"}, {"upon", "on"}, {"atop", "on"}, {"in", "in"}, {"into", "in"}, {"inside", "in"},
      {"to", "to"}, {"at", "to"}, {"off", "off"}, {"out", "out"}, {"from", "from"}, {"of", "of"}, {"with", "with"},
      {"not", "not"}, {"never", "not"}, {"no", "not"}, {"and", "and"}, {"then", "then"}, {",", ","},
      {"it", "it"}, {"them", "it"}, {"they", "it"}, {"its", "its"}, {"their", "its"},
  };
  return m;
}

// Courtesy and filler words: read, and dropped.
const std::set<std::string>& fillers() {
  // Only words that change nothing: "next", "one", "some", "other", "that", "there", "any", "right" and
  // the like are not here, because they would (next to, one fruit, the other fruit): an instruction with
  // them is refused, naming them.
  static const std::set<std::string> f = {"the", "a", "an", "please", "kindly", "could", "can", "would", "will", "you", "me",
                                          "i", "we", "us", "let", "lets", "just", "now", "for", "my", "your", "our", "here",
                                          "thanks", "thank", "okay", "ok", "first", "again", "too", "also", "up", "back",
                                          "robot", "hey", "ahead", "anymore", "good", "quick", "thorough", "afterwards", "finally",
                                          "so", "still", "currently", "already", "yet", "done", "see", "getting", "properly", "nice",
                                          "nicely", "quickly", "carefully", "gently", "well"};
  return f;
}

bool is_object(const std::string& w) {
  return kFruits.count(w) || kContainers.count(w) || w == "plate" || w == "sponge" || w == "lid" || w == "table" || w == "basin";
}
bool is_verb(const std::string& w) {
  static const std::set<std::string> v = {"put", "take", "get", "wash", "fill", "pour", "empty", "organize", "keep", "touch", "make", "do", "nothing"};
  return v.count(w) > 0;
}

// The words of an instruction: lower case, contractions opened ("don't" -> "do not"), hyphens and
// apostrophes dropped, commas kept as words.
std::vector<std::string> words_of(const std::string& instruction) {
  std::string s;
  for (char c : instruction) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto replace_all = [&](const std::string& a, const std::string& b) {
    for (std::size_t p = 0; (p = s.find(a, p)) != std::string::npos; p += b.size()) s.replace(p, a.size(), b);
  };
  for (const char* q : {"\xe2\x80\x99", "`"}) replace_all(q, "'");
  replace_all("can't", "can not");
  replace_all("won't", "will not");
  replace_all("n't", " not");
  replace_all("'d ", " would ");
  replace_all("'s ", " is ");
  replace_all("'re ", " are ");
  replace_all("'ll ", " will ");
  std::string t;
  for (char c : s) {
    if (c == ',' || c == ';' || c == ':') t += " , ";
    else if (c == '-' || c == '/') t += ' ';
    else if (std::isalnum(static_cast<unsigned char>(c)) || c == ' ' || c == '\t') t += c;
    else if (c == '.' || c == '!' || c == '?' || c == '\'' || c == '"' || c == '(' || c == ')') t += ' ';
    else t += c;  // anything else stays part of a word, which will then be unknown
  }
  std::vector<std::string> w;
  std::istringstream in(t);
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

struct Clause {
  std::vector<std::string> w;
  bool negated = false;
  bool requested = false;  // "should", "make sure": a state sentence asks for that state
};

struct Reader {
  std::vector<Task> tasks;
  std::set<std::string> leave_alone;  // "leave the apple where it is", "don't touch the lime"
  std::set<std::string> no_wash;      // "don't wash the apple"
  std::vector<std::string> last;      // what "it" and "them" name
  std::string error;

  bool fail(const Clause& c, const std::string& why) {
    std::string text;
    for (const auto& x : c.w) text += (text.empty() ? "" : " ") + x;
    error = "cannot make '" + (c.negated ? "not " + text : text) + "' into a task: " + why;
    return false;
  }

  // A list of objects from w[k]: "banana", "banana and apple", "banana , apple and orange", "it".
  // Every fruit forms set `all`, `color`. Advances k past it.
  struct Objects {
    std::vector<std::string> ids;
    bool all_fruit = false;
    std::string color;
    std::set<std::string> except;
    std::map<std::string, std::string> colors;  // "the green apple": the colour the planner must find
  };
  bool objects(const std::vector<std::string>& w, std::size_t& k, Objects& o) {
    const std::size_t start = k;
    for (;;) {
      if (k < w.size() && w[k] == "it") {
        if (last.empty()) return false;
        o.ids.insert(o.ids.end(), last.begin(), last.end());
        ++k;
      } else {
        std::size_t q = k;
        bool all = false;
        if (q < w.size() && w[q] == "all") {
          all = true;
          ++q;
        }
        if (q + 1 < w.size() && w[q] == "of" && all) ++q;  // "all of the fruit"
        std::string color;
        if (q < w.size() && (w[q] == "green" || w[q] == "red" || w[q] == "yellow")) color = w[q++];
        if (q < w.size() && w[q] == "fruit") {
          o.all_fruit = true;
          o.color = color;
          k = q + 1;
        } else if (!color.empty() && q < w.size() && kFruits.count(w[q])) {  // "the green apple"
          o.ids.push_back(w[q]);
          o.colors[w[q]] = color;
          k = q + 1;
        } else if (!all && color.empty() && q < w.size() && is_object(w[q]) && w[q] != "water") {
          o.ids.push_back(w[q]);
          k = q + 1;
        } else {
          break;
        }
      }
      // "and" or "," followed by another object continues the list.
      if (k + 1 < w.size() && (w[k] == "and" || w[k] == ",") && (is_object(w[k + 1]) || w[k + 1] == "all" || w[k + 1] == "green" || w[k + 1] == "red" || w[k + 1] == "yellow")) {
        if (starts_object(w, k + 1)) {
          ++k;
          continue;
        }
      }
      break;
    }
    // "except the lime", "but the lime", "but not the lime"
    if ((o.all_fruit) && k < w.size() && (w[k] == "except" || w[k] == "but")) {
      std::size_t q = k + 1;
      if (q < w.size() && w[q] == "not") ++q;
      Objects ex;
      if (q < w.size() && objects(w, q, ex) && !ex.ids.empty()) {
        o.except.insert(ex.ids.begin(), ex.ids.end());
        k = q;
      }
    }
    return k > start;
  }
  // Whether an object phrase ("all", a colour, then an object or "fruit") starts at w[k].
  static bool starts_object(const std::vector<std::string>& w, std::size_t k) {
    if (k < w.size() && w[k] == "all") ++k;
    if (k < w.size() && (w[k] == "green" || w[k] == "red" || w[k] == "yellow")) ++k;
    return k < w.size() && (is_object(w[k]) || w[k] == "fruit") && w[k] != "water";
  }

  // "on|in|to PLACE" at w[k]; "down" is the table.
  bool place(const std::vector<std::string>& w, std::size_t& k, std::string& dest) {
    if (k + 1 < w.size() && (w[k] == "on" || w[k] == "in" || w[k] == "to") && w[k + 1] == "it" && last.size() == 1) {  // "put the lid on it"
      dest = last.front();
      k += 2;
      return true;
    }
    if (k < w.size() && w[k] == "down") {
      dest = "table";
      ++k;
      return true;
    }
    if (k + 1 < w.size() && (w[k] == "on" || w[k] == "in" || w[k] == "to") && is_object(w[k + 1]) && w[k + 1] != "water") {
      dest = w[k + 1];
      k += 2;
      return true;
    }
    if (k + 2 < w.size() && w[k] == "on" && w[k + 1] == "of" && is_object(w[k + 2])) {  // "on top of" (top dropped)
      dest = w[k + 2];
      k += 3;
      return true;
    }
    return false;
  }
  // "off|out of|from|off of PLACE" at w[k].
  bool source(const std::vector<std::string>& w, std::size_t& k, std::string& src) {
    std::size_t q = k;
    if (q < w.size() && (w[q] == "off" || w[q] == "out")) {
      ++q;
      if (q < w.size() && (w[q] == "of" || w[q] == "from")) ++q;
    } else if (q < w.size() && w[q] == "from") {
      ++q;
    } else {
      return false;
    }
    if (q < w.size() && is_object(w[q]) && w[q] != "water") {
      src = w[q];
      k = q + 1;
      return true;
    }
    return false;
  }

  void add(Task t) { tasks.push_back(std::move(t)); }
  static std::string colour_of(const Objects& o, const std::string& id) {
    const auto it = o.colors.find(id);
    return it == o.colors.end() ? std::string() : it->second;
  }
  void put_all(const Objects& o, const std::string& dest) {
    if (o.all_fruit) {
      Task t;
      t.kind = TaskKind::kOrganize;
      t.target = dest;
      t.color = o.color;
      t.except = o.except;
      add(t);
    }
    for (const auto& id : o.ids) {
      Task t;
      t.kind = TaskKind::kPut;
      t.object = id;
      t.target = dest;
      t.color = colour_of(o, id);
      add(t);
    }
  }
  void keep_off(const Objects& o, const std::string& src) {
    for (const auto& id : o.ids) {
      Task t;
      t.kind = TaskKind::kKeepOff;
      t.object = id;
      t.target = src;
      t.color = colour_of(o, id);
      add(t);
    }
  }
  void wash(const Objects& o) {
    if (o.all_fruit) {
      Task t;
      t.kind = TaskKind::kWash;
      t.all_fruits = o.color.empty();
      t.green_fruits = o.color == "green";
      t.color = o.color;
      t.except = o.except;
      add(t);
    }
    for (const auto& id : o.ids) {
      Task t;
      t.kind = TaskKind::kWash;
      t.object = id;
      t.color = colour_of(o, id);
      add(t);
    }
  }
  void fill(const std::string& target, const std::string& from) {
    Task t;
    t.kind = target == "cup" && from.empty() ? TaskKind::kGetWater : TaskKind::kPour;
    t.target = target;
    t.object = from;
    add(t);
  }
  void empty(const std::string& what, const std::string& into) {
    Task t;
    if (into.empty() || into == "basin") {
      t.kind = TaskKind::kEmpty;
      t.object = what;
    } else {
      t.kind = TaskKind::kPour;
      t.object = what;
      t.target = into;
    }
    add(t);
  }
  void remember(const Objects& o) {
    if (!o.ids.empty()) last = o.ids;
  }

  // One clause.
  bool clause(Clause c) {
    auto& w = c.w;
    // Leading "do not", "not", "never", "make sure", "I want": the negation and the request mode.
    while (!w.empty() && (w.front() == "do" || w.front() == "modal" || w.front() == "not")) {
      if (w.front() == "do" && w.size() > 1 && w[1] == "nothing") break;
      if (w.front() == "not") c.negated = !c.negated;
      if (w.front() == "modal") c.requested = true;
      w.erase(w.begin());
    }
    if (w.empty()) return fail(c, "no request in it");
    const std::string v = w.front();
    std::size_t k = 1;
    Objects o;
    std::string dest, src;
    auto rest_is = [&](std::size_t at) { return at == w.size(); };

    if (v == "give") {  // "give the bowl a scrub": the verb after the objects
      for (std::size_t j = 1; j < w.size(); ++j) {
        if (w[j] == "wash") {
          std::vector<std::string> r = {"wash"};
          r.insert(r.end(), w.begin() + 1, w.begin() + static_cast<std::ptrdiff_t>(j));
          r.insert(r.end(), w.begin() + static_cast<std::ptrdiff_t>(j) + 1, w.end());
          c.w = r;
          return clause(c);
        }
      }
      return fail(c, "expected what to give it (a wash, a rinse, a scrub)");
    }
    // What continues the clause before it: "..., not on the plate" (not there), "..., just not the
    // banana" (left out of every fruit).
    if (c.negated && !tasks.empty()) {
      std::size_t q = 0;
      std::string d;
      if (place(w, q, d) && q == w.size() && !last.empty()) {
        Objects prev;
        prev.ids = last;
        keep_off(prev, d);
        return true;
      }
      Objects ex;
      q = 0;
      Task& prev = tasks.back();
      const bool every = prev.kind == TaskKind::kOrganize || (prev.kind == TaskKind::kWash && prev.object.empty());
      if (every && objects(w, q, ex) && q == w.size() && !ex.ids.empty() && !ex.all_fruit) {
        prev.except.insert(ex.ids.begin(), ex.ids.end());
        return true;
      }
    }
    if (v == "nothing" || (v == "do" && w.size() == 2 && w[1] == "nothing")) {
      add(Task{TaskKind::kNothing, "", "", false, false, {}, ""});
      return true;
    }
    if (v == "organize") {  // "tidy up the desk"
      if (k < w.size() && w[k] == "table") ++k;
      Task t;
      t.kind = TaskKind::kOrganize;
      if (k < w.size() && (w[k] == "except" || w[k] == "but")) {
        std::size_t q = k + 1;
        Objects ex;
        if (!objects(w, q, ex) || ex.ids.empty()) return fail(c, "'except' names no object");
        t.except.insert(ex.ids.begin(), ex.ids.end());
        k = q;
      }
      if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "' after the request to tidy up");
      if (c.negated) {
        add(Task{TaskKind::kNothing, "", "", false, false, {}, ""});
        return true;
      }
      add(t);
      return true;
    }
    if (v == "put" || (v == "get" && k < w.size() && w[k] != "cup" && w[k] != "water")) {
      // put X on D [and Y in E]; get/take forms with a source are below
      if (v == "get") {
        // "get the banana off the plate": take; "get the banana onto the plate": put
        std::size_t q = k;
        Objects probe;
        if (objects(w, q, probe) && source(w, q, src)) return take(c, 1);
      }
      if (k < w.size() && w[k] == "down") {  // "put down the banana"
        ++k;
        if (!objects(w, k, o) || !rest_is(k)) return fail(c, "expected what to put down");
        if (c.negated) return fail(c, "'do not put down' is not a task");
        put_all(o, "table");
        remember(o);
        return true;
      }
      if (k < w.size() && w[k] == "water") {  // "put water in the bowl"
        ++k;
        if (!place(w, k, dest) || !rest_is(k)) return fail(c, "expected where the water goes");
        if (c.negated) empty(dest, "");
        else fill(dest, "");
        return true;
      }
      for (bool first = true;; first = false) {
        Objects oi;
        if (!objects(w, k, oi)) return fail(c, first ? "expected what to put" : "expected another object after 'and'");
        if (!place(w, k, dest)) {
          if (c.negated && rest_is(k)) {  // "don't move the apple": leave it alone
            leave_alone.insert(oi.ids.begin(), oi.ids.end());
            remember(oi);
            return true;
          }
          return fail(c, "expected where to put it (on, in or into a place)");
        }
        if (oi.all_fruit && k < w.size() && (w[k] == "except" || w[k] == "but")) {  // "put all fruit on the plate except the lime"
          std::size_t q = k + 1;
          if (q < w.size() && w[q] == "not") ++q;
          Objects ex;
          if (!objects(w, q, ex) || ex.ids.empty()) return fail(c, "'except' names no object");
          oi.except.insert(ex.ids.begin(), ex.ids.end());
          k = q;
        }
        if (c.negated) keep_off(oi, dest);
        else put_all(oi, dest);
        if (c.negated && oi.all_fruit) return fail(c, "'do not put every fruit' is not a task");
        remember(oi);
        if (rest_is(k)) return true;
        if (w[k] == "and" || w[k] == ",") {
          ++k;
          continue;
        }
        return fail(c, "unexpected '" + w[k] + "'");
      }
    }
    if (v == "take") return take(c, 1);
    if (v == "keep" || (v == "touch" && c.negated)) {
      if (!objects(w, k, o)) return fail(c, "expected what to leave");
      if (v == "keep" && k + 1 == w.size() && (w[k] == "clean" || w[k] == "wash" || w[k] == "dirty" || w[k] == "full" || w[k] == "empty")) {  // "keep the cup full"
        w.erase(w.begin());
        return state(c, true);
      }
      if (v == "keep" && source(w, k, src)) {  // "keep the banana off the plate"
        if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
        keep_off(o, src);
        remember(o);
        return true;
      }
      if (v == "keep" && place(w, k, dest)) {  // "leave the banana on the plate"
        if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
        if (c.negated) keep_off(o, dest);
        else put_all(o, dest);
        remember(o);
        return true;
      }
      // "leave the apple where it is / alone", "don't touch the lime"
      if (k < w.size() && w[k] == "where") {
        ++k;
        if (k < w.size() && w[k] == "it") ++k;
        if (k < w.size() && (w[k] == "is" || w[k] == "be")) ++k;
      } else if (k < w.size() && w[k] == "alone") {
        ++k;
      }
      if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
      if (c.negated && v == "keep") return fail(c, "'do not leave' names no task");
      if (o.all_fruit) return fail(c, "leaving every fruit alone is not a task");
      leave_alone.insert(o.ids.begin(), o.ids.end());
      remember(o);
      return true;
    }
    if (v == "wash") {
      if (!objects(w, k, o)) return fail(c, "expected what to wash");
      // "rinse the lime off in the sink", "scrub it with the sponge": how and where it is washed is the planner's
      while (k < w.size()) {
        if (w[k] == "off") {
          ++k;
        } else if (k + 1 < w.size() && (w[k] == "in" || w[k] == "to") && w[k + 1] == "basin") {
          k += 2;
        } else if (k + 1 < w.size() && w[k] == "with" && (w[k + 1] == "sponge" || w[k + 1] == "water")) {
          k += 2;
        } else {
          break;
        }
      }
      if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
      if (c.negated) {  // "don't wash the bowl": left unwashed
        if (o.all_fruit) return fail(c, "'do not wash the fruit' names no task");
        no_wash.insert(o.ids.begin(), o.ids.end());
      } else {
        wash(o);
      }
      remember(o);
      return true;
    }
    if (v == "fill") {
      if (!objects(w, k, o) || o.all_fruit || o.ids.size() != 1) return fail(c, "expected one container to fill");
      if (k + 1 < w.size() && w[k] == "with" && w[k + 1] == "water") k += 2;
      if (k < w.size() && (w[k] == "from" || w[k] == "in" || w[k] == "of")) {  // "with the water in the mug", "from the kettle"
        ++k;
        if (k >= w.size() || !is_object(w[k])) return fail(c, "expected what to fill it from");
        src = w[k++];
      }
      if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
      if (c.negated) {
        leave_alone.insert(o.ids.front());
      } else {
        fill(o.ids.front(), src);
      }
      remember(o);
      return true;
    }
    if (v == "pour") {
      // pour [water] [from|out of|in|of X] [in|into|to Y];  pour X in Y;  pour out X
      if (k < w.size() && w[k] == "water") ++k;
      if (k < w.size() && (w[k] == "away" || (w[k] == "out" && !(k + 1 < w.size() && w[k + 1] == "of")))) ++k;  // "pour out the cup", "pour away"
      if (k < w.size() && (w[k] == "from" || w[k] == "of" || w[k] == "in" || (w[k] == "out" && k + 1 < w.size() && w[k + 1] == "of"))) {
        // a source only when a destination follows, or with "from" / "out of"
        std::size_t q = k + (w[k] == "out" ? 2 : 1);
        if (q < w.size() && is_object(w[q])) {
          const bool explicit_source = w[k] == "from" || w[k] == "out" || w[k] == "of";
          if (explicit_source || (q + 1 < w.size() && (w[q + 1] == "in" || w[q + 1] == "to" || w[q + 1] == "on" || w[q + 1] == "away"))) {
            src = w[q];
            k = q + 1;
          }
        }
      } else if (k < w.size() && is_object(w[k]) && w[k] != "water") {  // "pour the cup into the bowl"
        src = w[k++];
      }
      if (k < w.size() && w[k] == "water") ++k;  // "pour the kettle's water into the cup" (its dropped)
      if (k < w.size() && w[k] == "its") ++k;
      if (k < w.size() && w[k] == "away") ++k;  // "pour the water in the kettle away"
      if (k < w.size() && (w[k] == "in" || w[k] == "to" || w[k] == "on") && k + 1 < w.size() && is_object(w[k + 1])) {
        dest = w[k + 1];
        k += 2;
      }
      if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
      if (dest.empty() && src.empty()) return fail(c, "expected where to pour the water");
      if (c.negated) {
        if (!src.empty()) leave_alone.insert(src);
        if (!dest.empty()) leave_alone.insert(dest);
        return true;
      }
      if (dest.empty() || dest == "basin") empty(src, "");
      else if (!src.empty() && src == "water") fill(dest, "");
      else if (src.empty()) fill(dest, "");
      else {
        Task t;
        t.kind = TaskKind::kPour;
        t.object = src;
        t.target = dest;
        add(t);
      }
      last = {dest.empty() ? src : dest};
      return true;
    }
    if (v == "empty") {
      if (!objects(w, k, o) || o.all_fruit || o.ids.size() != 1) return fail(c, "expected one container to empty");
      if (k < w.size() && (w[k] == "out" || w[k] == "away")) ++k;
      std::string into;
      if (k + 1 < w.size() && (w[k] == "in" || w[k] == "to" || w[k] == "on") && is_object(w[k + 1])) {
        into = w[k + 1];
        k += 2;
      }
      if (!rest_is(k)) return fail(c, "unexpected '" + w[k] + "'");
      if (c.negated) leave_alone.insert(o.ids.front());
      else empty(o.ids.front(), into);
      remember(o);
      return true;
    }
    if (v == "get" || v == "make" || v == "cup" || v == "water") {
      // "get a cup of water", "make me a cup of water", "a cup of water please", "get water into the kettle"
      std::size_t q = v == "cup" || v == "water" ? 0 : 1;
      if (q + 2 < w.size() + 0 && w[q] == "cup" && w[q + 1] == "of" && w[q + 2] == "water" && q + 3 == w.size()) {
        if (c.negated) return fail(c, "a negated request for water is not a task");
        fill("cup", "");
        last = {"cup"};
        return true;
      }
      if (q < w.size() && w[q] == "water") {
        ++q;
        if (place(w, q, dest) && rest_is(q)) {  // "no water in the cup": empty it
          if (c.negated) empty(dest, "");
          else fill(dest, "");
          last = {dest};
          return true;
        }
      }
      if (v == "make") {  // "make the bowl clean": a state sentence
        w.erase(w.begin());
        return state(c, true);
      }
      if (v == "get") return fail(c, "expected a cup of water, or water into a container");
    }
    return state(c, c.requested);
  }

  // take X off|out of|from Y [...]
  bool take(Clause& c, std::size_t k) {
    auto& w = c.w;
    Objects o;
    std::string src;
    if (!objects(w, k, o) || o.all_fruit) return fail(c, "expected what to take");
    if (!source(w, k, src)) return fail(c, "expected where to take it from (off, out of or from a place)");
    if (k != w.size()) return fail(c, "unexpected '" + w[k] + "'");
    if (c.negated) {
      leave_alone.insert(o.ids.begin(), o.ids.end());
    } else {
      keep_off(o, src);
    }
    remember(o);
    return true;
  }

  // "the cup should be full", "the banana on the plate", "the bowl shouldn't be dirty", "I want the
  // fruit in the bowl", "the cup is empty" (a statement: no task, but what "it" names).
  bool state(Clause& c, bool requested) {
    auto& w = c.w;
    std::size_t k = 0;
    Objects o;
    if (!objects(w, k, o)) return fail(c, "'" + (w.empty() ? std::string() : w.front()) + "' starts no request this planner reads");
    bool statement = false, negated = c.negated;
    // The verbs of the state: "should", "must", "needs to", "is", "be", "has"; "not" anywhere among them.
    bool have = false;
    while (k < w.size() && (w[k] == "modal" || w[k] == "be" || w[k] == "is" || w[k] == "to" || w[k] == "not" || w[k] == "have" || w[k] == "do")) {
      if (w[k] == "modal") requested = true;
      if (w[k] == "is") statement = !(k + 1 < w.size() && w[k + 1] == "to");  // "the banana is to go in the bowl" asks
      if (w[k] == "not") negated = !negated;
      if (w[k] == "have") have = true;
      ++k;
    }
    if (requested) statement = false;
    std::string dest;
    enum { kNone, kOn, kClean, kDirty, kFull, kEmptyState } what = kNone;
    if (have && k < w.size() && w[k] == "water") {
      what = kFull;
      ++k;
    } else if (k + 1 < w.size() && w[k] == "with" && w[k + 1] == "water") {
      what = kFull;
      k += 2;
    } else if (place(w, k, dest)) {
      what = kOn;
    } else if (k < w.size() && (w[k] == "clean" || w[k] == "wash" || w[k] == "dirty" || w[k] == "full" || w[k] == "empty")) {
      what = w[k] == "clean" || w[k] == "wash" ? kClean : w[k] == "dirty" ? kDirty : w[k] == "full" ? kFull : kEmptyState;
      ++k;
      if (what == kFull && k + 1 < w.size() && w[k] == "of" && w[k + 1] == "water") k += 2;
      if (what == kFull && k + 1 < w.size() && w[k] == "with" && w[k + 1] == "water") k += 2;
    }
    if (what == kNone || k != w.size()) return fail(c, "expected a place (on, in), clean, dirty, full or empty after the subject");
    remember(o);
    if (statement) return true;  // a description of the scene: nothing asked
    if (what == kDirty) {
      what = kClean;
      negated = !negated;
      if (negated) return fail(c, "this planner does not dirty things");
    }
    if (what == kEmptyState) {
      what = kFull;
      negated = !negated;
    }
    switch (what) {
      case kOn:
        if (negated) {
          if (o.all_fruit) return fail(c, "keeping every fruit off a place is not a task");
          keep_off(o, dest);
        } else {
          put_all(o, dest);
        }
        return true;
      case kClean:
        if (negated) return fail(c, "this planner does not dirty things");
        wash(o);
        return true;
      case kFull:
        if (o.all_fruit) return fail(c, "fruit holds no water");
        for (const auto& id : o.ids) {
          if (negated) empty(id, "");
          else fill(id, "");
        }
        return true;
      default:
        return fail(c, "no request in it");
    }
  }
};

}  // namespace

std::optional<std::vector<Task>> read_instruction(const std::string& instruction, std::string& error) {
  const std::vector<std::string> raw = words_of(instruction);
  std::vector<std::string> w;
  std::vector<std::string> unknown;
  for (std::size_t k = 0; k < raw.size(); ++k) {
    const std::string& x = raw[k];
    const std::string next = k + 1 < raw.size() ? raw[k + 1] : "";
    if ((x == "clean" || x == "tidy" || x == "clear") && (next == "up" || next == "off" || next == "away")) {  // "clean up", "clear off the table"
      w.push_back("organize");
      ++k;
      continue;
    }
    if (x == "top" && next == "up") {  // "top up the kettle"
      w.push_back("fill");
      ++k;
      continue;
    }
    if (x == "make" && next == "sure") {
      w.push_back("modal");
      ++k;
      continue;
    }
    if ((x == "apart" && next == "from") || (x == "other" && next == "than")) {
      w.push_back("except");
      ++k;
      continue;
    }
    if (x == "on" && next == "top" && k + 2 < raw.size() && raw[k + 2] == "of") {
      w.push_back("on");
      k += 2;
      continue;
    }
    const auto it = synonyms().find(x);
    if (it != synonyms().end()) {
      if (!it->second.empty()) w.push_back(it->second);
    } else if (!fillers().count(x)) {
      if (std::find(unknown.begin(), unknown.end(), x) == unknown.end()) unknown.push_back(x);
    }
  }
  if (!unknown.empty()) {
    error = "cannot read";
    for (std::size_t k = 0; k < unknown.size(); ++k) error += (k ? ", '" : " '") + unknown[k] + "'";
    error += " in '" + instruction + "'";
    return std::nullopt;
  }
  if (w.empty()) {
    error = "'" + instruction + "' asks for nothing this planner reads";
    return std::nullopt;
  }
  // Clauses: cut at "then", at commas and "and" before a verb or a negation, and at "but" before a verb.
  std::vector<Clause> clauses(1);
  for (std::size_t k = 0; k < w.size(); ++k) {
    const std::string& x = w[k];
    const std::string next = k + 1 < w.size() ? w[k + 1] : "";
    const bool starts = is_verb(next) || next == "not" || next == "then" || next == "modal" || next == "it";
    const auto& so_far = clauses.back().w;
    const bool has_predicate = std::any_of(so_far.begin(), so_far.end(), [](const std::string& y) {
      return y == "on" || y == "in" || y == "to" || y == "wash" || y == "clean" || y == "dirty" || y == "full" || y == "empty" || y == "is" || y == "be" || y == "modal";
    });
    const bool object_clause = k > 0 && (x == "," || x == "and") && !clauses.back().w.empty() && has_predicate &&
                               (clauses.back().w.front() != "put" && clauses.back().w.front() != "take" && clauses.back().w.front() != "wash") &&
                               is_object(next) && next != "water";  // "the cup is empty, fill it"; "the banana on the plate and the pear in the bowl"
    const bool but_not_object = x == "but" && next == "not" && k + 2 < w.size() && is_object(w[k + 2]) && (k + 3 == w.size() || w[k + 3] == "and" || w[k + 3] == ",");
    if (x == "then" || ((x == "," || x == "and" || x == "but") && (starts || object_clause) && !but_not_object)) {
      if (!clauses.back().w.empty()) clauses.emplace_back();
      continue;
    }
    if (x == "," && clauses.back().w.empty()) continue;
    clauses.back().w.push_back(x);
  }
  if (clauses.back().w.empty()) clauses.pop_back();
  Reader r;
  for (auto& c : clauses) {
    // "and then", a dangling comma
    while (!c.w.empty() && (c.w.back() == "," || c.w.back() == "and")) c.w.pop_back();
    if (c.w.empty()) continue;
    if (!r.clause(c)) {
      error = r.error + " (in '" + instruction + "')";
      return std::nullopt;
    }
  }
  // What is to be left alone is left out of every "every fruit" task, and may not be asked for too.
  for (auto& t : r.tasks) {
    const bool every_fruit = t.kind == TaskKind::kWash && t.object.empty();
    if (t.kind == TaskKind::kOrganize || every_fruit) {
      t.except.insert(r.leave_alone.begin(), r.leave_alone.end());
      if (every_fruit) t.except.insert(r.no_wash.begin(), r.no_wash.end());
      continue;
    }
    if (t.kind == TaskKind::kWash && r.no_wash.count(t.object)) {
      error = "'" + instruction + "' asks both to wash " + t.object + " and not to";
      return std::nullopt;
    }
    if ((t.kind == TaskKind::kPour || t.kind == TaskKind::kGetWater) && t.object.empty()) t.except = r.leave_alone;  // not a source of water
    if (r.leave_alone.count(t.object) || (t.kind != TaskKind::kKeepOff && r.leave_alone.count(t.target) && t.kind != TaskKind::kPut)) {
      error = "'" + instruction + "' asks both to leave " + (r.leave_alone.count(t.object) ? t.object : t.target) + " as it is and to change it";
      return std::nullopt;
    }
  }
  // A "not on the plate" that a later "on the bowl" of the same object already implies is dropped.
  std::vector<Task> out;
  for (std::size_t k = 0; k < r.tasks.size(); ++k) {
    const Task& t = r.tasks[k];
    if (t.kind == TaskKind::kKeepOff &&
        std::any_of(r.tasks.begin() + static_cast<std::ptrdiff_t>(k) + 1, r.tasks.end(), [&](const Task& u) { return u.kind == TaskKind::kPut && u.object == t.object && u.target != t.target; }))
      continue;
    out.push_back(t);
  }
  if (out.empty()) out.push_back(Task{TaskKind::kNothing, "", "", false, false, {}, ""});
  return out;
}

std::optional<Task> parse_task(const std::string& instruction, std::string& error) {
  auto tasks = read_instruction(instruction, error);
  if (!tasks) return std::nullopt;
  if (tasks->size() != 1) {
    error = "'" + instruction + "' asks for " + std::to_string(tasks->size()) + " tasks";
    return std::nullopt;
  }
  return tasks->front();
}

// The first version's template grammar, unchanged but for its name: the instruction set's baseline.
std::optional<Task> parse_template(const std::string& instruction, std::string& error) {
  std::string s;
  for (char c : instruction) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<std::string> w;
  {
    std::stringstream ss(s);
    std::string word;
    while (ss >> word) {
      while (!word.empty() && (word.back() == '.' || word.back() == '!' || word.back() == ',')) word.pop_back();
      if (!word.empty() && word != "the" && word != "a" && word != "an" && word != "please") w.push_back(word);
    }
  }
  auto at = [&](std::size_t k) { return k < w.size() ? w[k] : std::string(); };
  Task t;
  if (at(0) == "organize" || at(0) == "organise" || at(0) == "tidy" || at(0) == "sort") {
    t.kind = TaskKind::kOrganize;
    return t;
  }
  if ((at(0) == "put" || at(0) == "place") && w.size() == 4 && (at(2) == "onto" || at(2) == "on" || at(2) == "into" || at(2) == "in")) {
    t.kind = TaskKind::kPut;
    t.object = at(1);
    t.target = at(3);
    return t;
  }
  if (at(0) == "get" && at(1) == "cup" && at(2) == "of" && at(3) == "water" && w.size() == 4) {
    t.kind = TaskKind::kGetWater;
    t.target = "cup";
    return t;
  }
  if (at(0) == "pour" || at(0) == "point") {  // paper 003 writes task #8 "point water into kettle"
    t.kind = TaskKind::kPour;
    if (at(1) == "water" && at(2) == "from" && at(4) == "into" && w.size() == 6) {
      t.object = at(3);
      t.target = at(5);
      return t;
    }
    if (at(1) == "water" && at(2) == "into" && w.size() == 4) {
      t.target = at(3);
      return t;
    }
  }
  if (at(0) == "wash" || at(0) == "clean") {
    t.kind = TaskKind::kWash;
    if (at(1) == "green" && (at(2) == "fruits" || at(2) == "fruit") && w.size() == 3) {
      t.green_fruits = true;
      return t;
    }
    if (w.size() == 2) {
      t.object = at(1);
      return t;
    }
  }
  error = "'" + instruction + "' is not a task this planner reads (organize the desktop; put X onto/into Y; get a cup of water; pour water [from X] into Y; wash X; wash the green fruits)";
  return std::nullopt;
}

}  // namespace sgflow::atomic
