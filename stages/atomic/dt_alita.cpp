// DT-Alita's dataset: the vocabularies, the reader of raw_data / task_action and the import into the
// semantic network. The protocol is in dt_alita_protocol.cpp, the simulator and judge in dt_alita_judge.cpp.
#include "dt_alita.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sgflow::atomic::dt_alita {

const std::vector<std::string>& object_names() {
  static const std::vector<std::string> v = {"manipulator", "sponge", "cup", "bowl", "plate", "apple", "banana", "orange", "kettle", "lid"};
  return v;
}
const std::vector<std::string>& predicate_names() {
  static const std::vector<std::string> v = {"nothing", "above", "behind", "front", "below", "left", "right", "on", "under", "in", "with", "hold"};
  return v;
}
const std::vector<std::string>& operation_names() {
  static const std::vector<std::string> v = {"start", "stop", "approach", "grasp", "movetogether", "place", "pourinto", "push", "stir", "hold", "nothing"};
  return v;
}
const std::vector<std::string>& action_object_names() {
  static const std::vector<std::string> v = {"start", "stop", "sponge", "cup", "bowl", "plate", "banana", "apple", "orange", "kettle", "lid"};
  return v;
}

namespace {

std::vector<std::string> fields(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

[[noreturn]] void fail(const std::string& file, int line, const std::string& what) {
  throw std::runtime_error(file + ":" + std::to_string(line) + ": " + what);
}

double number(const std::string& file, int line, const std::string& text, const char* what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) fail(file, line, std::string(what) + " '" + text + "' is not a number");
  return v;
}

int code(const std::string& file, int line, const std::string& text, std::size_t vocabulary, const char* what) {
  const bool digits = !text.empty() && text.size() <= 4 && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const int v = digits ? std::stoi(text) : -1;
  if (v < 0 || v >= static_cast<int>(vocabulary)) {
    fail(file, line, std::string(what) + " '" + text + "' is not a code of the vocabulary (0-" + std::to_string(vocabulary - 1) + ")");
  }
  return v;
}

std::string category_of(const std::string& name) {
  if (name == "apple" || name == "banana" || name == "orange") return "fruit";
  if (name == "cup" || name == "bowl" || name == "kettle") return "container";
  if (name == "plate") return "surface";
  return "tool";  // sponge, lid
}

std::string metres(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace

SceneRecord read_scene(const std::string& raw_file, const std::string& action_file) {
  SceneRecord s;
  s.raw_file = raw_file;
  s.action_file = action_file;
  s.id = std::filesystem::path(raw_file).stem().string();
  if (s.id.empty() || s.id.size() > 9 || !std::all_of(s.id.begin(), s.id.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    throw std::runtime_error(raw_file + ": a scene file is named by its number (N.txt): the dev/test split is by its parity");
  }
  s.number = std::stoi(s.id);
  std::ifstream raw(raw_file);
  if (!raw) throw std::runtime_error(raw_file + ": cannot be read");
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;
  int ln = 0;
  for (std::string line; std::getline(raw, line);) {
    ++ln;
    auto f = fields(line);
    if (f.empty()) continue;
    rows.push_back(std::move(f));
    lines.push_back(ln);
  }
  if (rows.empty()) throw std::runtime_error(raw_file + ": no objects");
  const auto& names = object_names();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& f = rows[i];
    if (std::find(names.begin(), names.end(), f[0]) == names.end()) fail(raw_file, lines[i], "unknown object '" + f[0] + "' (the dataset's objects: manipulator, sponge, cup, bowl, plate, apple, banana, orange, kettle, lid)");
    if (f.size() != 8 + rows.size()) {
      fail(raw_file, lines[i], f[0] + ": " + std::to_string(f.size()) + " fields, expected 8 + " + std::to_string(rows.size()) +
                                   " (name, 4 box numbers, x y z, one relation code per object of the scene)");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (rows[j][0] == f[0]) fail(raw_file, lines[i], "a second " + f[0] + " (line " + std::to_string(lines[j]) + "): objects are named by class, one per class");
    }
    Object o;
    o.name = f[0];
    for (int k = 0; k < 4; ++k) o.box[k] = number(raw_file, lines[i], f[1 + static_cast<std::size_t>(k)], "box number");
    for (int k = 0; k < 3; ++k) o.position[k] = number(raw_file, lines[i], f[5 + static_cast<std::size_t>(k)], "coordinate");
    o.has_position = !(o.position[0] == -1 && o.position[1] == 1 && o.position[2] == 1);
    s.objects.push_back(o);
  }
  int held_at = 0;  // the line of the first "hold"
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const int c = code(raw_file, lines[i], rows[i][8 + k], predicate_names().size(), "relation code");
      if (c == 0) continue;
      if (k == i) fail(raw_file, lines[i], rows[i][0] + " is related to itself (code " + rows[i][8 + k] + ")");
      const std::string& p = predicate_names()[static_cast<std::size_t>(c)];
      if (p == "hold" && (rows[i][0] == "manipulator" || rows[k][0] == "manipulator")) {
        if (held_at != 0) fail(raw_file, lines[i], "a second object held by the manipulator (the first on line " + std::to_string(held_at) + ")");
        held_at = lines[i];
      }
      s.relations.push_back({rows[i][0], p, rows[k][0]});
    }
  }

  std::ifstream act(action_file);
  if (!act) throw std::runtime_error(action_file + ": cannot be read (the task_action file of " + raw_file + ")");
  ln = 0;
  for (std::string line; std::getline(act, line);) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto f = fields(line);
    if (f.empty()) continue;
    if (s.instruction.empty()) {
      const auto b = line.find_first_not_of(" \t"), e = line.find_last_not_of(" \t");
      s.instruction = line.substr(b, e - b + 1);
      if (std::none_of(s.instruction.begin(), s.instruction.end(), [](unsigned char c) { return std::isalpha(c); })) {
        fail(action_file, ln, "the first line is the instruction, not codes ('" + s.instruction + "')");
      }
      continue;
    }
    if (f.size() != 2) fail(action_file, ln, "expected two codes (operation object), got " + std::to_string(f.size()) + " fields");
    const int op = code(action_file, ln, f[0], operation_names().size(), "operation code");
    const int ob = code(action_file, ln, f[1], action_object_names().size(), "object code");
    s.annotation.push_back({operation_names()[static_cast<std::size_t>(op)], action_object_names()[static_cast<std::size_t>(ob)]});
  }
  if (s.instruction.empty()) throw std::runtime_error(action_file + ": no instruction (its first line)");
  if (s.annotation.size() < 2 || !(s.annotation.front() == Action{"start", "start"}) || !(s.annotation.back() == Action{"stop", "stop"})) {
    throw std::runtime_error(action_file + ": the annotated actions must open with 0 0 (start start) and close with 1 1 (stop stop)");
  }
  s.network = import_network(s);
  return s;
}

std::vector<SceneRecord> read_dataset(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(dir + ": not a folder");
  std::vector<fs::path> tasks;
  if (fs::is_directory(fs::path(dir) / "raw_data", ec)) {
    tasks.push_back(dir);
  } else {
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      if (e.is_directory() && fs::is_directory(e.path() / "raw_data", ec)) tasks.push_back(e.path());
    }
  }
  if (tasks.empty()) throw std::runtime_error(dir + ": no task folder (a folder with raw_data/ and task_action/, or a folder of them)");
  std::sort(tasks.begin(), tasks.end());
  std::vector<SceneRecord> out;
  for (const auto& t : tasks) {
    std::vector<SceneRecord> scenes;
    for (const auto& e : fs::directory_iterator(t / "raw_data", ec)) {
      if (e.path().extension() != ".txt") continue;
      SceneRecord s = read_scene(e.path().string(), (t / "task_action" / e.path().filename()).string());
      s.task = t.filename().string();
      scenes.push_back(std::move(s));
    }
    std::sort(scenes.begin(), scenes.end(), [](const SceneRecord& a, const SceneRecord& b) { return a.number != b.number ? a.number < b.number : a.id < b.id; });
    for (auto& s : scenes) out.push_back(std::move(s));
  }
  if (out.empty()) throw std::runtime_error(dir + ": no scene (raw_data/*.txt)");
  return out;
}

SemanticNetwork import_network(const SceneRecord& s) {
  SemanticNetwork n;
  auto entity = [](const std::string& name) { return name == "manipulator" ? std::string("gripper") : name; };
  for (const auto& o : s.objects) {
    if (o.name == "manipulator") continue;
    n.attributes.push_back({o.name, "class", o.name});
    n.attributes.push_back({o.name, "category", category_of(o.name)});
    if (o.has_position) {
      n.attributes.push_back({o.name, "x", metres(o.position[0])});
      n.attributes.push_back({o.name, "y", metres(o.position[1])});
      n.attributes.push_back({o.name, "z", metres(o.position[2])});
    }
    std::ostringstream box;
    box << o.box[0] << ' ' << o.box[1] << ' ' << o.box[2] << ' ' << o.box[3];
    n.attributes.push_back({o.name, "box", box.str()});
  }
  for (const auto& r : s.relations) {
    if (r.predicate == "hold" && (r.subject == "manipulator" || r.object == "manipulator")) {
      // The code sits in the row of whichever comes first in the file; either way the hand holds the other.
      n.relations.push_back({"gripper", "holding", r.subject == "manipulator" ? r.object : r.subject});
    } else {
      n.relations.push_back({entity(r.subject), r.predicate, entity(r.object)});
    }
  }
  return n;
}

}  // namespace sgflow::atomic::dt_alita
