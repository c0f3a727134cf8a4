#include "pddl.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <functional>
#include <memory>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

namespace sgflow::pddl {

PddlError::PddlError(const std::string& file, int line, int col, const std::string& message)
    : std::runtime_error(line > 0 ? file + ":" + std::to_string(line) + ":" + std::to_string(col) + ": " + message : file + ": " + message),
      file_(file),
      line_(line) {}

namespace {

// ---------------------------------------------------------------------------------------------------
// S-expressions with positions.

struct Node {
  std::string atom;               // empty for a list
  std::vector<Node> list;
  bool is_list = false;
  int line = 0, col = 0;
};

class Reader {
 public:
  Reader(const std::string& text, std::string file) : text_(text), file_(std::move(file)) {}

  Node read_document() {
    skip();
    if (pos_ >= text_.size()) fail(line_, col_, "empty file: expected '(define ...)'");
    Node n = read();
    skip();
    if (pos_ < text_.size()) fail(line_, col_, "unexpected text after the closing ')' of define");
    return n;
  }

  [[noreturn]] void fail(int line, int col, const std::string& m) const { throw PddlError(file_, line, col, m); }

 private:
  void advance() {
    if (text_[pos_] == '\n') {
      ++line_;
      col_ = 1;
    } else {
      ++col_;
    }
    ++pos_;
  }
  void skip() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == ';') {
        while (pos_ < text_.size() && text_[pos_] != '\n') advance();
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        advance();
      } else {
        break;
      }
    }
  }
  Node read() {
    skip();
    Node n;
    n.line = line_;
    n.col = col_;
    if (pos_ >= text_.size()) fail(line_, col_, "unexpected end of file");
    const char c = text_[pos_];
    if (c == ')') fail(line_, col_, "unexpected ')'");
    if (c == '(') {
      // Reading (and every pass over the tree after it) recurses once per level: 20 000 nested '('
      // overflowed the stack (fuzz_pddl). Real domains nest about ten deep.
      if (depth_ >= kMaxPddlNesting) fail(line_, col_, "lists nested deeper than " + std::to_string(kMaxPddlNesting));
      ++depth_;
      n.is_list = true;
      advance();
      for (;;) {
        skip();
        if (pos_ >= text_.size()) fail(n.line, n.col, "'(' is never closed");
        if (text_[pos_] == ')') {
          advance();
          break;
        }
        n.list.push_back(read());
      }
      --depth_;
      return n;
    }
    while (pos_ < text_.size()) {
      const char d = text_[pos_];
      if (std::isspace(static_cast<unsigned char>(d)) || d == '(' || d == ')' || d == ';') break;
      if (static_cast<unsigned char>(d) < 32 || static_cast<unsigned char>(d) > 126) fail(line_, col_, "unexpected character (byte " + std::to_string(static_cast<unsigned char>(d)) + ")");
      n.atom += static_cast<char>(std::tolower(static_cast<unsigned char>(d)));
      advance();
    }
    return n;
  }

  const std::string& text_;
  std::string file_;
  std::size_t pos_ = 0;
  int line_ = 1, col_ = 1;
  int depth_ = 0;
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw PddlError(path, 0, 0, "cannot open file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Parser {
 public:
  explicit Parser(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void fail(const Node& n, const std::string& m) const { throw PddlError(file_, n.line, n.col, m); }

  const Node& list(const Node& n, const std::string& what) const {
    if (!n.is_list) fail(n, "expected " + what + ", got '" + n.atom + "'");
    return n;
  }
  const std::string& symbol(const Node& n, const std::string& what) const {
    if (n.is_list || n.atom.empty()) fail(n, "expected " + what);
    return n.atom;
  }
  bool head_is(const Node& n, const char* word) const { return n.is_list && !n.list.empty() && !n.list[0].is_list && n.list[0].atom == word; }

  // A typed list "a b - t c - u d" (d of type object); `typed` false: no dashes allowed.
  std::vector<std::pair<std::string, std::string>> typed_list(const std::vector<Node>& items, std::size_t from, const std::string& what,
                                                              std::vector<const Node*>* where = nullptr) const {
    std::vector<std::pair<std::string, std::string>> out;
    std::vector<std::size_t> pending;
    for (std::size_t i = from; i < items.size(); ++i) {
      const Node& n = items[i];
      if (!n.is_list && n.atom == "-") {
        if (i + 1 >= items.size()) fail(n, "'-' without a type after it in " + what);
        const Node& t = items[i + 1];
        if (head_is(t, "either")) fail(t, "(either ...) types are not supported");
        const std::string& type = symbol(t, "a type name after '-'");
        if (pending.empty()) fail(n, "'-' with nothing before it in " + what);
        for (std::size_t k : pending) out[k].second = type;
        pending.clear();
        ++i;
        continue;
      }
      out.emplace_back(symbol(n, what), "object");
      if (where) where->push_back(&n);
      pending.push_back(out.size() - 1);
    }
    return out;
  }

 protected:
  std::string file_;
};

class DomainParser : public Parser {
 public:
  using Parser::Parser;

  Domain parse(const Node& root) {
    d_.file = file_;
    d_.types.push_back({"object", -1});
    list(root, "'(define (domain NAME) ...)'");
    if (!head_is(root, "define")) fail(root, "expected '(define (domain NAME) ...)'");
    if (root.list.size() < 2 || !head_is(root.list[1], "domain") || root.list[1].list.size() != 2) {
      fail(root.list.size() < 2 ? root : root.list[1], "expected '(domain NAME)' after define");
    }
    d_.name = symbol(root.list[1].list[1], "the domain's name");
    std::vector<const Node*> actions;
    for (std::size_t i = 2; i < root.list.size(); ++i) {
      const Node& s = list(root.list[i], "a section such as (:predicates ...)");
      const std::string& key = symbol(s.list.empty() ? s : s.list[0], "a section keyword");
      if (key == ":requirements") {
        for (std::size_t k = 1; k < s.list.size(); ++k) {
          const std::string& r = symbol(s.list[k], "a requirement");
          static const std::set<std::string> ok = {":strips", ":typing", ":negative-preconditions", ":equality"};
          if (!ok.count(r)) fail(s.list[k], "requirement " + r + " is not supported (supported: :strips :typing :negative-preconditions :equality)");
          d_.requirements.push_back(r);
        }
      } else if (key == ":types") {
        parse_types(s);
      } else if (key == ":constants") {
        std::vector<const Node*> where;
        for (const auto& [name, type] : typed_list(s.list, 1, "the constants", &where)) {
          const int t = d_.type_index(type);
          if (t < 0) fail(*where[d_.constants.size()], "unknown type '" + type + "'");
          d_.constants.push_back(name);
          d_.constant_types.push_back(t);
        }
      } else if (key == ":predicates") {
        for (std::size_t k = 1; k < s.list.size(); ++k) parse_predicate(s.list[k]);
      } else if (key == ":action") {
        actions.push_back(&s);
      } else if (key == ":functions" || key == ":durative-action" || key == ":derived") {
        fail(s, key + " is not supported (typed STRIPS with negative preconditions only)");
      } else {
        fail(s.list[0], "unknown section '" + key + "'");
      }
    }
    for (const Node* a : actions) parse_action(*a);
    return std::move(d_);
  }

 private:
  void parse_types(const Node& s) {
    std::vector<const Node*> where;
    const auto pairs = typed_list(s.list, 1, "the types", &where);
    // Declare every name first, then resolve parents (a parent may be declared later in the list).
    for (const auto& [name, parent] : pairs) {
      if (name == "object") continue;
      if (d_.type_index(name) < 0) d_.types.push_back({name, -1});
      if (parent != "object" && d_.type_index(parent) < 0) d_.types.push_back({parent, -1});
    }
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      const auto& [name, parent] = pairs[i];
      if (name == "object") continue;
      const int t = d_.type_index(name);
      const int p = d_.type_index(parent);
      d_.types[static_cast<std::size_t>(t)].parent = p == 0 ? -1 : p;
      // Refuse cycles.
      int guard = 0;
      for (int x = p; x > 0; x = d_.types[static_cast<std::size_t>(x)].parent) {
        if (x == t || ++guard > 1000) fail(*where[i], "type '" + name + "' is its own ancestor");
      }
    }
  }

  void parse_predicate(const Node& n) {
    list(n, "a predicate such as (at ?x - object)");
    if (n.list.empty()) fail(n, "empty predicate");
    Predicate p;
    p.name = symbol(n.list[0], "a predicate name");
    if (d_.predicate_index(p.name) >= 0) fail(n, "predicate '" + p.name + "' is declared twice");
    std::vector<const Node*> where;
    const auto params = typed_list(n.list, 1, "the predicate's parameters", &where);
    for (std::size_t i = 0; i < params.size(); ++i) {
      if (params[i].first.empty() || params[i].first[0] != '?') fail(*where[i], "predicate parameters start with '?'");
      const int t = d_.type_index(params[i].second);
      if (t < 0) fail(*where[i], "unknown type '" + params[i].second + "'");
      p.types.push_back(t);
    }
    d_.predicates.push_back(std::move(p));
  }

  void parse_action(const Node& s) {
    Action a;
    a.line = s.line;
    if (s.list.size() < 2) fail(s, "(:action NAME ...) needs a name");
    a.name = symbol(s.list[1], "the action's name");
    for (const auto& other : d_.actions) {
      if (other.name == a.name) fail(s, "action '" + a.name + "' is defined twice");
    }
    const Node* pre = nullptr;
    const Node* eff = nullptr;
    for (std::size_t i = 2; i < s.list.size(); i += 2) {
      const std::string& key = symbol(s.list[i], "a keyword (:parameters, :precondition or :effect)");
      if (i + 1 >= s.list.size()) fail(s.list[i], key + " has no value");
      const Node& v = s.list[i + 1];
      if (key == ":parameters") {
        list(v, "a parameter list");
        std::vector<const Node*> where;
        const auto params = typed_list(v.list, 0, "the parameters", &where);
        for (std::size_t k = 0; k < params.size(); ++k) {
          if (params[k].first.size() < 2 || params[k].first[0] != '?') fail(*where[k], "action parameters start with '?'");
          const std::string name = params[k].first.substr(1);
          if (std::find(a.parameters.begin(), a.parameters.end(), name) != a.parameters.end()) fail(*where[k], "parameter ?" + name + " is declared twice");
          const int t = d_.type_index(params[k].second);
          if (t < 0) fail(*where[k], "unknown type '" + params[k].second + "'");
          a.parameters.push_back(name);
          a.parameter_types.push_back(t);
        }
      } else if (key == ":precondition") {
        pre = &v;
      } else if (key == ":effect") {
        eff = &v;
      } else {
        fail(s.list[i], "unknown action keyword '" + key + "'");
      }
    }
    if (pre) conjunction(*pre, a, a.precondition, false);
    if (eff) conjunction(*eff, a, a.effect, true);
    if (!eff) fail(s, "action '" + a.name + "' has no :effect");
    d_.actions.push_back(std::move(a));
  }

  void conjunction(const Node& n, const Action& a, std::vector<Literal>& out, bool effect) {
    if (n.is_list && n.list.empty()) return;  // ()
    if (head_is(n, "and")) {
      for (std::size_t i = 1; i < n.list.size(); ++i) conjunction(n.list[i], a, out, effect);
      return;
    }
    for (const char* word : {"or", "imply", "exists", "forall", "when", "increase", "decrease"}) {
      if (head_is(n, word)) fail(n, std::string("'") + word + "' is not supported (conjunctions of literals only)");
    }
    out.push_back(literal(n, a, effect));
  }

  Literal literal(const Node& n, const Action& a, bool effect) {
    list(n, "a literal such as (at ?x ?y) or (not (at ?x ?y))");
    Literal l;
    const Node* atom = &n;
    if (head_is(n, "not")) {
      if (n.list.size() != 2) fail(n, "(not ...) takes one atom");
      l.negated = true;
      atom = &list(n.list[1], "an atom inside (not ...)");
      if (head_is(*atom, "not")) fail(*atom, "double negation");
    }
    if (atom->list.empty()) fail(*atom, "empty atom");
    const std::string& name = symbol(atom->list[0], "a predicate name");
    if (name == "=") {
      if (effect) fail(*atom, "'=' cannot be an effect");
      l.equality = true;
      if (atom->list.size() != 3) fail(*atom, "(= a b) takes two terms");
    } else {
      l.predicate = d_.predicate_index(name);
      if (l.predicate < 0) fail(atom->list[0], "unknown predicate '" + name + "'");
      const auto& p = d_.predicates[static_cast<std::size_t>(l.predicate)];
      if (atom->list.size() - 1 != p.types.size()) {
        fail(*atom, "predicate '" + name + "' takes " + std::to_string(p.types.size()) + " argument(s), got " + std::to_string(atom->list.size() - 1));
      }
    }
    for (std::size_t i = 1; i < atom->list.size(); ++i) {
      const std::string& t = symbol(atom->list[i], "a term");
      Term term;
      if (t[0] == '?') {
        const auto it = std::find(a.parameters.begin(), a.parameters.end(), t.substr(1));
        if (it == a.parameters.end()) fail(atom->list[i], "unknown parameter " + t + " in action '" + a.name + "'");
        term.variable = true;
        term.index = static_cast<int>(it - a.parameters.begin());
        if (!l.equality) {
          const int want = d_.predicates[static_cast<std::size_t>(l.predicate)].types[i - 1];
          const int have = a.parameter_types[static_cast<std::size_t>(term.index)];
          if (!d_.subtype(have, want) && !d_.subtype(want, have)) {
            fail(atom->list[i], t + " is a " + d_.types[static_cast<std::size_t>(have)].name + " but '" + name + "' wants a " +
                                    d_.types[static_cast<std::size_t>(want)].name);
          }
        }
      } else {
        const auto it = std::find(d_.constants.begin(), d_.constants.end(), t);
        if (it == d_.constants.end()) fail(atom->list[i], "unknown constant '" + t + "' (declare it under :constants)");
        term.index = static_cast<int>(it - d_.constants.begin());
      }
      l.args.push_back(term);
    }
    return l;
  }

  Domain d_;
};

class ProblemParser : public Parser {
 public:
  ProblemParser(const Domain& d, std::string file) : Parser(std::move(file)), d_(d) {}

  Problem parse(const Node& root) {
    p_.file = file_;
    p_.objects = d_.constants;
    p_.object_types = d_.constant_types;
    for (std::size_t i = 0; i < p_.objects.size(); ++i) index_[p_.objects[i]] = static_cast<int>(i);
    list(root, "'(define (problem NAME) ...)'");
    if (!head_is(root, "define")) fail(root, "expected '(define (problem NAME) ...)'");
    if (root.list.size() < 2 || !head_is(root.list[1], "problem") || root.list[1].list.size() != 2) {
      fail(root.list.size() < 2 ? root : root.list[1], "expected '(problem NAME)' after define");
    }
    p_.name = symbol(root.list[1].list[1], "the problem's name");
    const Node* init = nullptr;
    const Node* goal = nullptr;
    for (std::size_t i = 2; i < root.list.size(); ++i) {
      const Node& s = list(root.list[i], "a section such as (:objects ...)");
      const std::string& key = symbol(s.list.empty() ? s : s.list[0], "a section keyword");
      if (key == ":domain") {
        if (s.list.size() != 2) fail(s, "(:domain NAME) takes one name");
        if (symbol(s.list[1], "the domain's name") != d_.name) fail(s.list[1], "problem is for domain '" + s.list[1].atom + "', but the domain file defines '" + d_.name + "'");
      } else if (key == ":objects") {
        std::vector<const Node*> where;
        const auto objs = typed_list(s.list, 1, "the objects", &where);
        for (std::size_t k = 0; k < objs.size(); ++k) {
          const int t = d_.type_index(objs[k].second);
          if (t < 0) fail(*where[k], "unknown type '" + objs[k].second + "'");
          if (index_.count(objs[k].first)) fail(*where[k], "object '" + objs[k].first + "' is declared twice");
          index_[objs[k].first] = static_cast<int>(p_.objects.size());
          p_.objects.push_back(objs[k].first);
          p_.object_types.push_back(t);
        }
      } else if (key == ":init") {
        init = &s;
      } else if (key == ":goal") {
        if (s.list.size() != 2) fail(s, "(:goal ...) takes one formula");
        goal = &s.list[1];
      } else if (key == ":requirements") {
        continue;
      } else if (key == ":metric") {
        fail(s, ":metric is not supported");
      } else {
        fail(s.list[0], "unknown section '" + key + "'");
      }
    }
    if (!init) fail(root, "the problem has no (:init ...)");
    if (!goal) fail(root, "the problem has no (:goal ...)");
    std::set<Atom> seen;
    for (std::size_t i = 1; i < init->list.size(); ++i) {
      const Node& a = init->list[i];
      if (head_is(a, "not")) fail(a, "(not ...) in :init (the initial state lists what is true)");
      Atom atom = ground_atom(a);
      if (seen.insert(atom).second) p_.init.push_back(std::move(atom));
    }
    goals(*goal);
    return std::move(p_);
  }

 private:
  Atom ground_atom(const Node& n) {
    list(n, "an atom such as (at robot kitchen)");
    if (n.list.empty()) fail(n, "empty atom");
    Atom a;
    const std::string& name = symbol(n.list[0], "a predicate name");
    a.predicate = d_.predicate_index(name);
    if (a.predicate < 0) fail(n.list[0], "unknown predicate '" + name + "'");
    const auto& pred = d_.predicates[static_cast<std::size_t>(a.predicate)];
    if (n.list.size() - 1 != pred.types.size()) {
      fail(n, "predicate '" + name + "' takes " + std::to_string(pred.types.size()) + " argument(s), got " + std::to_string(n.list.size() - 1));
    }
    for (std::size_t i = 1; i < n.list.size(); ++i) {
      const std::string& o = symbol(n.list[i], "an object name");
      const auto it = index_.find(o);
      if (it == index_.end()) fail(n.list[i], "unknown object '" + o + "'");
      const int t = p_.object_types[static_cast<std::size_t>(it->second)];
      if (!d_.subtype(t, pred.types[i - 1])) {
        fail(n.list[i], o + " is a " + d_.types[static_cast<std::size_t>(t)].name + " but '" + name + "' wants a " +
                            d_.types[static_cast<std::size_t>(pred.types[i - 1])].name);
      }
      a.args.push_back(it->second);
    }
    return a;
  }

  void goals(const Node& n) {
    if (n.is_list && n.list.empty()) return;
    if (head_is(n, "and")) {
      for (std::size_t i = 1; i < n.list.size(); ++i) goals(n.list[i]);
      return;
    }
    for (const char* word : {"or", "imply", "exists", "forall"}) {
      if (head_is(n, word)) fail(n, std::string("'") + word + "' in the goal is not supported (a conjunction of literals only)");
    }
    GoalLiteral g;
    if (head_is(n, "not")) {
      if (n.list.size() != 2) fail(n, "(not ...) takes one atom");
      g.negated = true;
      g.atom = ground_atom(n.list[1]);
    } else {
      g.atom = ground_atom(n);
    }
    p_.goal.push_back(std::move(g));
  }

  const Domain& d_;
  Problem p_;
  std::unordered_map<std::string, int> index_;
};

}  // namespace

int Domain::type_index(const std::string& n) const {
  for (std::size_t i = 0; i < types.size(); ++i) {
    if (types[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

int Domain::predicate_index(const std::string& n) const {
  for (std::size_t i = 0; i < predicates.size(); ++i) {
    if (predicates[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

bool Domain::subtype(int type, int of) const {
  if (of == 0) return true;
  for (int t = type; t > 0; t = types[static_cast<std::size_t>(t)].parent) {
    if (t == of) return true;
  }
  return false;
}

int Problem::object_index(const std::string& n) const {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i] == n) return static_cast<int>(i);
  }
  return -1;
}

std::string Problem::atom_text(const Domain& d, const Atom& a) const {
  std::string s = "(" + d.predicates[static_cast<std::size_t>(a.predicate)].name;
  for (int o : a.args) s += " " + objects[static_cast<std::size_t>(o)];
  return s + ")";
}

Domain parse_domain(const std::string& text, const std::string& file) {
  Reader r(text, file);
  return DomainParser(file).parse(r.read_document());
}

Domain load_domain(const std::string& path) { return parse_domain(read_file(path), path); }

Problem parse_problem(const Domain& domain, const std::string& text, const std::string& file) {
  Reader r(text, file);
  return ProblemParser(domain, file).parse(r.read_document());
}

Problem load_problem(const Domain& domain, const std::string& path) { return parse_problem(domain, read_file(path), path); }

std::string step_text(const Step& s) {
  std::string out = "(" + s.action;
  for (const auto& a : s.arguments) out += " " + a;
  return out + ")";
}

std::vector<Step> parse_plan(const std::string& text, const std::string& file) {
  std::vector<Step> out;
  std::istringstream in(text);
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (const auto c = line.find(';'); c != std::string::npos) line.resize(c);
    const auto b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos) continue;
    const auto e = line.find_last_not_of(" \t\r");
    if (line[b] != '(' || line[e] != ')') throw PddlError(file, no, static_cast<int>(b) + 1, "expected '(action arg ...)'");
    std::istringstream words(line.substr(b + 1, e - b - 1));
    Step s;
    std::string w;
    while (words >> w) {
      std::transform(w.begin(), w.end(), w.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
      if (s.action.empty()) {
        s.action = w;
      } else {
        s.arguments.push_back(w);
      }
    }
    if (s.action.empty()) throw PddlError(file, no, static_cast<int>(b) + 1, "empty step '()'");
    out.push_back(std::move(s));
  }
  return out;
}

std::string validate_plan(const Domain& d, const Problem& p, const std::vector<Step>& plan) {
  std::set<Atom> state(p.init.begin(), p.init.end());
  auto instantiate = [](const Literal& l, const std::vector<int>& binding) {
    Atom a;
    a.predicate = l.predicate;
    for (const Term& t : l.args) a.args.push_back(t.variable ? binding[static_cast<std::size_t>(t.index)] : t.index);
    return a;
  };
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const Step& s = plan[k];
    const std::string where = "step " + std::to_string(k + 1) + " " + step_text(s) + ": ";
    const Action* act = nullptr;
    for (const auto& a : d.actions) {
      if (a.name == s.action) act = &a;
    }
    if (!act) return where + "unknown action '" + s.action + "'";
    if (s.arguments.size() != act->parameters.size()) {
      return where + "'" + act->name + "' takes " + std::to_string(act->parameters.size()) + " argument(s), got " + std::to_string(s.arguments.size());
    }
    std::vector<int> binding;
    for (std::size_t i = 0; i < s.arguments.size(); ++i) {
      const int o = p.object_index(s.arguments[i]);
      if (o < 0) return where + "unknown object '" + s.arguments[i] + "'";
      if (!d.subtype(p.object_types[static_cast<std::size_t>(o)], act->parameter_types[i])) {
        return where + s.arguments[i] + " is not a " + d.types[static_cast<std::size_t>(act->parameter_types[i])].name;
      }
      binding.push_back(o);
    }
    for (const Literal& l : act->precondition) {
      if (l.equality) {
        const int a = l.args[0].variable ? binding[static_cast<std::size_t>(l.args[0].index)] : l.args[0].index;
        const int b = l.args[1].variable ? binding[static_cast<std::size_t>(l.args[1].index)] : l.args[1].index;
        if ((a == b) == l.negated) return where + "precondition " + std::string(l.negated ? "(not (= ...))" : "(= ...)") + " is false";
        continue;
      }
      const Atom a = instantiate(l, binding);
      if (state.count(a) == (l.negated ? 1U : 0U)) {
        return where + "precondition " + (l.negated ? "(not " + p.atom_text(d, a) + ")" : p.atom_text(d, a)) + " does not hold";
      }
    }
    std::vector<Atom> adds, dels;
    for (const Literal& l : act->effect) (l.negated ? dels : adds).push_back(instantiate(l, binding));
    for (const auto& a : dels) state.erase(a);
    for (auto& a : adds) state.insert(std::move(a));
  }
  for (const auto& g : p.goal) {
    if (state.count(g.atom) == (g.negated ? 1U : 0U)) {
      return "after the last step: goal " + (g.negated ? "(not " + p.atom_text(d, g.atom) + ")" : p.atom_text(d, g.atom)) + " does not hold";
    }
  }
  return {};
}

// ---------------------------------------------------------------------------------------------------
// Grounding.

std::string GroundTask::action_text(const Domain& d, const Problem& p, const GroundAction& a) const { return step_text(step(d, p, a)); }

Step GroundTask::step(const Domain& d, const Problem& p, const GroundAction& a) const {
  Step s;
  s.action = d.actions[static_cast<std::size_t>(a.schema)].name;
  for (int o : a.args) s.arguments.push_back(p.objects[static_cast<std::size_t>(o)]);
  return s;
}

namespace {

// Tuples of ints ([predicate, args...] atoms, [schema, binding...] actions) interned in one arena with an
// open-addressing table: an id per tuple and no allocation per tuple (a profile of the grounder with one
// std::vector<int> per key in std::unordered_map/set spent about 30 % of its time in malloc and free).
class TupleSet {
 public:
  static constexpr std::size_t kNone = SIZE_MAX;
  // The tuple's id, and whether it was new. `p` must not point into this set's own storage.
  std::pair<std::size_t, bool> insert(const int* p, std::size_t n) {
    if ((start_.size() + 1) * 2 > slots_.size()) grow();
    const std::uint64_t h = hash(p, n);
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = static_cast<std::size_t>(h) & mask;; i = (i + 1) & mask) {
      const std::size_t s = slots_[i];
      if (s == 0) {
        const std::size_t id = start_.size();
        start_.push_back(arena_.size());
        arena_.insert(arena_.end(), p, p + n);
        end_.push_back(arena_.size());
        hash_.push_back(h);
        slots_[i] = id + 1;
        return {id, true};
      }
      if (hash_[s - 1] == h && same(s - 1, p, n)) return {s - 1, false};
    }
  }
  [[nodiscard]] std::size_t find(const int* p, std::size_t n) const {
    if (slots_.empty()) return kNone;
    const std::uint64_t h = hash(p, n);
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = static_cast<std::size_t>(h) & mask;; i = (i + 1) & mask) {
      const std::size_t s = slots_[i];
      if (s == 0) return kNone;
      if (hash_[s - 1] == h && same(s - 1, p, n)) return s - 1;
    }
  }
  [[nodiscard]] const int* data(std::size_t id) const { return arena_.data() + start_[id]; }
  [[nodiscard]] std::size_t length(std::size_t id) const { return end_[id] - start_[id]; }
  [[nodiscard]] std::size_t size() const { return start_.size(); }

 private:
  static std::uint64_t hash(const int* p, std::size_t n) {
    std::uint64_t h = 1469598103934665603ULL ^ n;
    for (std::size_t k = 0; k < n; ++k) h = (h ^ static_cast<std::uint32_t>(p[k])) * 1099511628211ULL;
    return h ^ (h >> 29);
  }
  [[nodiscard]] bool same(std::size_t id, const int* p, std::size_t n) const {
    return end_[id] - start_[id] == n && std::equal(p, p + n, arena_.begin() + static_cast<std::ptrdiff_t>(start_[id]));
  }
  void grow() {
    std::vector<std::size_t> slots(std::max<std::size_t>(64, slots_.size() * 2), 0);
    const std::size_t mask = slots.size() - 1;
    for (std::size_t id = 0; id < start_.size(); ++id) {
      std::size_t i = static_cast<std::size_t>(hash_[id]) & mask;
      while (slots[i] != 0) i = (i + 1) & mask;
      slots[i] = id + 1;
    }
    slots_ = std::move(slots);
  }
  std::vector<int> arena_;
  std::vector<std::size_t> start_, end_;
  std::vector<std::uint64_t> hash_;
  std::vector<std::size_t> slots_;  // id + 1, or 0 for an empty slot
};

// Atoms are keyed as [predicate, args...].
std::vector<int> key_of(const Atom& a) {
  std::vector<int> k;
  k.reserve(a.args.size() + 1);
  k.push_back(a.predicate);
  k.insert(k.end(), a.args.begin(), a.args.end());
  return k;
}

class Grounder {
 public:
  Grounder(const Domain& d, const Problem& p) : d_(d), p_(p) {
    fluent_.assign(d.predicates.size(), false);
    for (const auto& a : d.actions) {
      for (const auto& l : a.effect) fluent_[static_cast<std::size_t>(l.predicate)] = true;
    }
    by_pred_.resize(d.predicates.size());
    index_.resize(d.predicates.size());
    for (std::size_t i = 0; i < d.predicates.size(); ++i) {
      if (d.predicates[i].types.size() > static_cast<std::size_t>(kMaxArity))
        throw PddlError(d.file, 1, 1, "predicate '" + d.predicates[i].name + "' has more than " + std::to_string(kMaxArity) + " arguments");
      index_[i].resize(d.predicates[i].types.size());
    }
    // Objects by type (with subtypes).
    of_type_.resize(d.types.size());
    for (std::size_t o = 0; o < p.objects.size(); ++o) {
      for (std::size_t t = 0; t < d.types.size(); ++t) {
        if (d.subtype(p.object_types[o], static_cast<int>(t))) of_type_[t].push_back(static_cast<int>(o));
      }
    }
    triggers_.resize(d.predicates.size());
    for (std::size_t s = 0; s < d.actions.size(); ++s) {
      const auto& a = d.actions[s];
      for (std::size_t j = 0; j < a.precondition.size(); ++j) {
        const auto& l = a.precondition[j];
        if (!l.negated && !l.equality) triggers_[static_cast<std::size_t>(l.predicate)].emplace_back(static_cast<int>(s), static_cast<int>(j));
      }
    }
  }

  GroundTask run() {
    for (const auto& a : p_.init) reach(a);
    for (const auto& a : d_.actions) {
      if (a.precondition.size() > 64) throw PddlError(d_.file, a.line, 1, "action '" + a.name + "' has more than 64 preconditions");
    }
    // Schemas without positive preconditions: every typed binding is a candidate once.
    for (std::size_t s = 0; s < d_.actions.size(); ++s) {
      bool any = false;
      for (const auto& l : d_.actions[s].precondition) any |= !l.negated && !l.equality;
      if (!any) {
        std::vector<int> binding(d_.actions[s].parameters.size(), -1);
        limit_ = SIZE_MAX;
        join(static_cast<int>(s), binding, 0);
        flush();
      }
    }
    std::vector<int> binding;
    int key[kMaxArity + 1];  // a copy: the join interns atoms, which may move the arena
    while (head_ < queue_.size()) {
      const std::size_t id = queue_[head_++];
      std::copy(atoms_.data(id), atoms_.data(id) + atoms_.length(id), key);
      for (const auto& [s, j] : triggers_[static_cast<std::size_t>(key[0])]) {
        const auto& act = d_.actions[static_cast<std::size_t>(s)];
        const auto& l = act.precondition[static_cast<std::size_t>(j)];
        binding.assign(act.parameters.size(), -1);
        int bound[kMaxArity];
        int nb = 0;
        if (!unify(l, key, binding, act, bound, nb)) continue;
        // Semi-naive: the other preconditions use atoms reached no later than this one, so each action is
        // found once, when the last of its preconditions is reached.
        limit_ = order_[id];
        join(s, binding, 1ULL << static_cast<unsigned>(j));
        flush();
      }
    }
    return finish();
  }

 private:
  static constexpr int kMaxArity = 32;

  // Binds the literal's variables to the atom's arguments; the variables it bound are listed in `bound`
  // (undone by the caller). False: they do not match (the partial bindings are undone here).
  bool unify(const Literal& l, const int* key, std::vector<int>& binding, const Action& act, int* bound, int& nb) const {
    nb = 0;
    for (std::size_t i = 0; i < l.args.size(); ++i) {
      const int o = key[i + 1];
      const Term& t = l.args[i];
      bool ok = true;
      if (!t.variable) {
        ok = t.index == o;
      } else {
        int& b = binding[static_cast<std::size_t>(t.index)];
        if (b >= 0) {
          ok = b == o;
        } else if (d_.subtype(p_.object_types[static_cast<std::size_t>(o)], act.parameter_types[static_cast<std::size_t>(t.index)])) {
          b = o;
          bound[nb++] = t.index;
        } else {
          ok = false;
        }
      }
      if (!ok) {
        for (int k = 0; k < nb; ++k) binding[static_cast<std::size_t>(bound[k])] = -1;
        nb = 0;
        return false;
      }
    }
    return true;
  }

  // Extends a partial binding over the remaining positive preconditions, then the free parameters.
  void join(int s, std::vector<int>& binding, std::uint64_t done) {
    const auto& act = d_.actions[static_cast<std::size_t>(s)];
    // A fully bound pending precondition is a lookup; otherwise take the one with the fewest candidates.
    int best = -1;
    std::size_t best_count = SIZE_MAX;
    const std::vector<std::size_t>* best_list = nullptr;
    for (std::size_t j = 0; j < act.precondition.size(); ++j) {
      const auto& l = act.precondition[j];
      if (((done >> j) & 1U) || l.negated || l.equality) continue;
      const auto pred = static_cast<std::size_t>(l.predicate);
      const std::vector<std::size_t>* list = &by_pred_[pred];
      bool all_bound = true;
      for (std::size_t i = 0; i < l.args.size(); ++i) {
        const Term& t = l.args[i];
        const int o = t.variable ? binding[static_cast<std::size_t>(t.index)] : t.index;
        if (o < 0) {
          all_bound = false;
          continue;
        }
        const auto& by_object = index_[pred][i];
        if (static_cast<std::size_t>(o) >= by_object.size() || by_object[static_cast<std::size_t>(o)].empty()) return;
        if (by_object[static_cast<std::size_t>(o)].size() < list->size()) list = &by_object[static_cast<std::size_t>(o)];
      }
      if (all_bound) {
        scratch_.clear();
        scratch_.push_back(l.predicate);
        for (const Term& t : l.args) scratch_.push_back(t.variable ? binding[static_cast<std::size_t>(t.index)] : t.index);
        const std::size_t found = atoms_.find(scratch_.data(), scratch_.size());
        if (found == TupleSet::kNone || !reached_[found] || order_[found] > limit_) return;
        done |= 1ULL << j;
        continue;
      }
      if (list->size() < best_count) {
        best_count = list->size();
        best = static_cast<int>(j);
        best_list = list;
      }
    }
    if (best >= 0) {
      const auto& l = act.precondition[static_cast<std::size_t>(best)];
      const std::uint64_t next = done | (1ULL << static_cast<unsigned>(best));
      for (const std::size_t id : *best_list) {
        if (order_[id] > limit_) break;  // lists are in reach order
        int bound[kMaxArity];
        int nb = 0;
        int atom[kMaxArity + 1];  // a copy: the join below interns atoms, which may move the arena
        std::copy(atoms_.data(id), atoms_.data(id) + atoms_.length(id), atom);
        if (!unify(l, atom, binding, act, bound, nb)) continue;
        join(s, binding, next);
        for (int k = 0; k < nb; ++k) binding[static_cast<std::size_t>(bound[k])] = -1;
      }
      return;
    }
    // Every positive precondition holds: bind the free parameters by type.
    for (std::size_t i = 0; i < binding.size(); ++i) {
      if (binding[i] >= 0) continue;
      for (int o : of_type_[static_cast<std::size_t>(act.parameter_types[i])]) {
        binding[i] = o;
        join(s, binding, done);
      }
      binding[i] = -1;
      return;
    }
    emit(s, binding);
  }

  Atom instantiate(const Literal& l, const std::vector<int>& binding) const {
    Atom a;
    a.predicate = l.predicate;
    for (const Term& t : l.args) a.args.push_back(t.variable ? binding[static_cast<std::size_t>(t.index)] : t.index);
    return a;
  }

  // The id of an atom given as [predicate, args...], interned (not reached) when new.
  std::size_t intern(const std::vector<int>& key) {
    const auto [id, fresh] = atoms_.insert(key.data(), key.size());
    if (fresh) {
      reached_.push_back(0);
      order_.push_back(SIZE_MAX);
    }
    return id;
  }

  std::size_t intern_literal(const Literal& l, const std::vector<int>& binding) {
    scratch_.clear();
    scratch_.push_back(l.predicate);
    for (const Term& t : l.args) scratch_.push_back(t.variable ? binding[static_cast<std::size_t>(t.index)] : t.index);
    return intern(scratch_);
  }

  void emit(int s, const std::vector<int>& binding) {
    const auto& act = d_.actions[static_cast<std::size_t>(s)];
    action_key_.clear();
    action_key_.push_back(s);
    action_key_.insert(action_key_.end(), binding.begin(), binding.end());
    if (!seen_actions_.insert(action_key_.data(), action_key_.size()).second) return;
    // Equalities and static negative preconditions are decided now.
    for (const auto& l : act.precondition) {
      if (l.equality) {
        const int a = l.args[0].variable ? binding[static_cast<std::size_t>(l.args[0].index)] : l.args[0].index;
        const int b = l.args[1].variable ? binding[static_cast<std::size_t>(l.args[1].index)] : l.args[1].index;
        if ((a == b) == l.negated) return;
      } else if (l.negated && !fluent_[static_cast<std::size_t>(l.predicate)]) {
        if (reached_[intern_literal(l, binding)]) return;
      }
    }
    // The action's atoms go into one flat list, in the order pre, pre_not, add, del (no allocation per action).
    Pending pa;
    pa.schema = s;
    pa.args_begin = pending_args_.size();
    pending_args_.insert(pending_args_.end(), binding.begin(), binding.end());
    pa.begin = pending_atoms_.size();
    for (const bool negated : {false, true}) {
      for (const auto& l : act.precondition) {
        if (l.equality || !fluent_[static_cast<std::size_t>(l.predicate)] || l.negated != negated) continue;
        pending_atoms_.push_back(intern_literal(l, binding));
        ++(negated ? pa.n_pre_not : pa.n_pre);
      }
    }
    for (const bool negated : {false, true}) {
      for (const auto& l : act.effect) {
        if (l.negated != negated) continue;
        const std::size_t id = intern_literal(l, binding);
        pending_atoms_.push_back(id);
        if (negated) {
          ++pa.n_del;
        } else {
          ++pa.n_add;
          deferred_.push_back(id);  // reached after the join: it may not grow the lists the join walks
        }
      }
    }
    pending_.push_back(pa);
  }

  void flush() {
    for (const std::size_t id : deferred_) reach_id(id);
    deferred_.clear();
  }

  void reach(const Atom& a) { reach_id(intern(key_of(a))); }

  void reach_id(std::size_t id) {
    if (reached_[id]) return;
    reached_[id] = 1;
    order_[id] = queue_.size();
    const int* key = atoms_.data(id);
    const auto pred = static_cast<std::size_t>(key[0]);
    by_pred_[pred].push_back(id);
    for (std::size_t i = 1; i < atoms_.length(id); ++i) {
      auto& by_object = index_[pred][i - 1];
      const auto o = static_cast<std::size_t>(key[i]);
      if (o >= by_object.size()) by_object.resize(std::max(o + 1, p_.objects.size()));
      by_object[o].push_back(id);
    }
    queue_.push_back(id);
  }

  GroundTask finish() {
    GroundTask t;
    std::vector<int> fact_of(atoms_.size(), -1);
    for (std::size_t i = 0; i < atoms_.size(); ++i) {
      if (!reached_[i]) continue;
      const int* key = atoms_.data(i);
      if (!fluent_[static_cast<std::size_t>(key[0])]) {
        ++t.static_facts;
        continue;
      }
      fact_of[i] = static_cast<int>(t.facts.size());
      Atom a;
      a.predicate = key[0];
      a.args.assign(key + 1, key + atoms_.length(i));
      t.facts.push_back(std::move(a));
    }
    t.actions.reserve(pending_.size());
    const std::size_t nargs_total = pending_args_.size();
    for (std::size_t q = 0; q < pending_.size(); ++q) {
      const Pending& pa = pending_[q];
      GroundAction g;
      g.schema = pa.schema;
      const std::size_t args_end = q + 1 < pending_.size() ? pending_[q + 1].args_begin : nargs_total;
      g.args.assign(pending_args_.begin() + static_cast<std::ptrdiff_t>(pa.args_begin), pending_args_.begin() + static_cast<std::ptrdiff_t>(args_end));
      const std::size_t* k = pending_atoms_.data() + pa.begin;
      g.pre.reserve(pa.n_pre);
      for (std::size_t i = 0; i < pa.n_pre; ++i) g.pre.push_back(fact_of[*k++]);  // reached: every positive precondition was
      for (std::size_t i = 0; i < pa.n_pre_not; ++i) {
        if (const int f = fact_of[*k++]; f >= 0) g.pre_not.push_back(f);
      }
      g.add.reserve(pa.n_add);
      for (std::size_t i = 0; i < pa.n_add; ++i) g.add.push_back(fact_of[*k++]);
      g.del.reserve(pa.n_del);
      for (std::size_t i = 0; i < pa.n_del; ++i) {
        if (const int f = fact_of[*k++]; f >= 0) g.del.push_back(f);
      }
      for (auto* v : {&g.pre, &g.pre_not, &g.add, &g.del}) {
        std::sort(v->begin(), v->end());
        v->erase(std::unique(v->begin(), v->end()), v->end());
      }
      // PDDL semantics: deletes first, then adds; an atom both added and deleted stays true.
      g.del.erase(std::remove_if(g.del.begin(), g.del.end(), [&](int f) { return std::binary_search(g.add.begin(), g.add.end(), f); }), g.del.end());
      t.actions.push_back(std::move(g));
    }
    pending_.clear();
    pending_args_.clear();
    pending_atoms_.clear();
    complement_negative_preconditions(t, fact_of);
    auto fact = [&](const Atom& a) {
      const std::vector<int> k = key_of(a);
      const std::size_t id = atoms_.find(k.data(), k.size());
      return id == TupleSet::kNone || !reached_[id] ? -1 : fact_of[id];
    };
    for (const auto& a : p_.init) {
      if (const int f = fact(a); f >= 0) t.init.push_back(f);
    }
    std::sort(t.init.begin(), t.init.end());
    std::set<Atom> init_set(p_.init.begin(), p_.init.end());
    for (const auto& g : p_.goal) {
      const bool is_static = !fluent_[static_cast<std::size_t>(g.atom.predicate)];
      const int f = fact(g.atom);
      if (g.negated) {
        if (is_static) {
          if (init_set.count(g.atom) && !t.goal_unreachable) {
            t.goal_unreachable = true;
            t.unreachable_goal = "(not " + p_.atom_text(d_, g.atom) + ")";
          }
        } else if (f >= 0) {
          t.goal_not.push_back(f);
        }
        continue;
      }
      if (is_static) {
        if (!init_set.count(g.atom) && !t.goal_unreachable) {
          t.goal_unreachable = true;
          t.unreachable_goal = p_.atom_text(d_, g.atom);
        }
        continue;
      }
      if (f < 0) {
        if (!t.goal_unreachable) {
          t.goal_unreachable = true;
          t.unreachable_goal = p_.atom_text(d_, g.atom);
        }
        continue;
      }
      t.goal.push_back(f);
    }
    // Complements in the initial state and the goal.
    std::vector<char> in_init(t.facts.size(), 0);
    for (int f : t.init) in_init[static_cast<std::size_t>(f)] = 1;
    for (std::size_t f = 0; f < complement_.size(); ++f) {
      if (complement_[f] >= 0 && !in_init[f]) t.init.push_back(complement_[f]);
    }
    std::sort(t.init.begin(), t.init.end());
    for (int f : t.goal_not) {
      if (complement_[static_cast<std::size_t>(f)] >= 0) t.goal.push_back(complement_[static_cast<std::size_t>(f)]);
    }
    t.goal_not.clear();
    return t;
  }

  // Negative preconditions (and goals) become positive preconditions on complement facts "not p", kept
  // true exactly when p is false: the search sees the same states, and the relaxed-plan heuristic sees
  // that an action needing (not p) must wait for whatever deletes p (FD's translator does the same).
  void complement_negative_preconditions(GroundTask& t, const std::vector<int>& fact_of) {
    const std::size_t nf = t.facts.size();
    std::vector<char> need(nf, 0);
    for (const auto& a : t.actions) {
      for (int f : a.pre_not) need[static_cast<std::size_t>(f)] = 1;
    }
    for (const auto& g : p_.goal) {
      if (!g.negated) continue;
      const std::vector<int> k = key_of(g.atom);
      const std::size_t id = atoms_.find(k.data(), k.size());
      if (id == TupleSet::kNone || !reached_[id] || !fluent_[static_cast<std::size_t>(g.atom.predicate)]) continue;
      if (const int f = fact_of[id]; f >= 0) need[static_cast<std::size_t>(f)] = 1;
    }
    complement_.assign(nf, -1);
    for (std::size_t f = 0; f < nf; ++f) {
      if (!need[f]) continue;
      complement_[f] = static_cast<int>(t.facts.size());
      Atom c = t.facts[f];
      c.predicate = -1 - c.predicate;  // "not p": a negative predicate index
      t.facts.push_back(std::move(c));
    }
    if (t.facts.size() == nf) return;  // no complements: nothing to change
    for (auto& a : t.actions) {
      const bool touched = !a.pre_not.empty() || std::any_of(a.add.begin(), a.add.end(), [&](int f) { return complement_[static_cast<std::size_t>(f)] >= 0; }) ||
                           std::any_of(a.del.begin(), a.del.end(), [&](int f) { return complement_[static_cast<std::size_t>(f)] >= 0; });
      if (!touched) continue;  // already sorted and unique
      std::vector<int> add = a.add, del = a.del;
      for (int f : a.add) {
        if (const int c = complement_[static_cast<std::size_t>(f)]; c >= 0) del.push_back(c);
      }
      for (int f : a.del) {
        if (const int c = complement_[static_cast<std::size_t>(f)]; c >= 0) add.push_back(c);
      }
      for (int f : a.pre_not) a.pre.push_back(complement_[static_cast<std::size_t>(f)]);
      a.pre_not.clear();
      for (auto* v : {&a.pre, &add, &del}) {
        std::sort(v->begin(), v->end());
        v->erase(std::unique(v->begin(), v->end()), v->end());
      }
      a.add = std::move(add);
      a.del = std::move(del);
    }
  }

  // A ground action before the facts are numbered: its arguments in pending_args_ from args_begin, its
  // atoms in pending_atoms_ from begin (pre, pre_not, add, del).
  struct Pending {
    int schema = 0;
    std::size_t args_begin = 0, begin = 0;
    std::uint32_t n_pre = 0, n_pre_not = 0, n_add = 0, n_del = 0;
  };

  const Domain& d_;
  const Problem& p_;
  std::vector<bool> fluent_;
  TupleSet atoms_;  // [predicate, args...] by atom id
  std::vector<std::vector<std::size_t>> by_pred_;
  std::vector<std::vector<std::vector<std::vector<std::size_t>>>> index_;  // [predicate][argument][object] -> atom ids
  std::vector<std::vector<int>> of_type_;
  std::vector<std::vector<std::pair<int, int>>> triggers_;
  TupleSet seen_actions_;  // [schema, binding...]
  std::vector<int> action_key_;
  std::vector<Pending> pending_;
  std::vector<int> pending_args_;
  std::vector<std::size_t> pending_atoms_;
  std::vector<std::size_t> deferred_;
  std::vector<char> reached_;
  std::vector<std::size_t> order_;  // position in queue_ (reach order)
  std::size_t limit_ = SIZE_MAX;    // the join uses atoms with order_ <= limit_
  std::vector<std::size_t> queue_;
  std::vector<int> complement_;     // fact -> its complement fact, or -1
  std::vector<int> scratch_;
  std::size_t head_ = 0;
};

}  // namespace

GroundTask ground(const Domain& d, const Problem& p) { return Grounder(d, p).run(); }

}  // namespace sgflow::pddl
