// diff: validates each expectation the sequencer sends (R_m after a sub-task, R* at the end) against the
// G* of the same world step, and reports wrong results and fail reasons (paper 000, Sec. III-C/D).
#include "diff.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <deque>
#include <sstream>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include <spawn.h>
#include <sys/wait.h>

extern char** environ;

namespace sgflow::diff {

class DiffStage : public Stage {
 public:
  static constexpr Input<msg::UnifiedSceneGraph> kGraph{"graph"};
  static constexpr Input<msg::Expectation> kExpected{"expected"};
  static constexpr Output<msg::ValidationReport> kReport{"report"};

  /// The validation's options as they are, and how many G* to keep.
  struct Settings : Options {
    std::size_t keep_graphs = 64;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("max_distance", &Settings::max_distance, "metres: G* nodes of its class nearer than this are preferred for a plan object").range(0.01, 10.0);
    b.param("reassociate_far", &Settings::reassociate_far,
            "a plan object with no node that near takes a leftover node of its class (false: it is reported missing)");
    b.param("keep_graphs", &Settings::keep_graphs, "how many recent G* to keep for expectations still to come").range(1, 100000);
  }

  static Contract contract() {
    Contract c("Paper 000's diff (Sec. III-C/D): expected relations against the relations of G*, as sparse binary tensors; D = E - O gives "
               "-1 wrong results (observed, not expected) and +1 fail reasons (expected, not observed), as tensor entries and sentences. "
               "Plan names are grounded in G* by class and nearest position. Run it with `sync: any` (its inputs arrive at different times).");
    c.input(kGraph, "G* of every capture sweep (kept by world step until an expectation asks for it)");
    c.input(kExpected, "what to validate: world step, R_m or R*, the plan's objects where last seen (connect with feedback: true from the sequencer)");
    c.output(kReport, "one ValidationReport per expectation");
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    options_ = s;
    keep_ = s.keep_graphs;
    return Status::ok();
  }

  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      const auto g = ctx.get(kGraph);
      graphs_[g->step] = g;
      while (graphs_.size() > keep_) graphs_.erase(graphs_.begin());
    }
    if (ctx.has(kExpected.name) && ctx.fresh(kExpected.name)) pending_.push_back(ctx.get(kExpected));
    while (!pending_.empty()) {
      const auto& ex = pending_.front();
      const auto it = graphs_.find(ex->step);
      if (it == graphs_.end()) break;
      msg::ValidationReport r = validate(*ex, *it->second, options_);
      ctx.count(r.success ? "passed" : "failed");
      Header h = ctx.default_header();
      h.sequence = ex->subtask;
      h.episode = ex->episode;
      ctx.emit_packet(kReport.name, make_packet<msg::ValidationReport>(std::move(r), h));
      pending_.pop_front();
    }
    return Status::ok();
  }

 private:
  Options options_;
  std::size_t keep_ = 64;
  std::map<std::uint32_t, std::shared_ptr<const msg::UnifiedSceneGraph>> graphs_;
  std::deque<std::shared_ptr<const msg::Expectation>> pending_;
};

namespace {

std::string dot_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o;
}

// Runs `dot -Tpng in -o out` without a shell; false when Graphviz is not installed or fails.
bool run_dot(const std::string& in, const std::string& out) {
  std::string a0 = "dot", a1 = "-Tpng", a2 = in, a3 = "-o", a4 = out;
  char* argv[] = {a0.data(), a1.data(), a2.data(), a3.data(), a4.data(), nullptr};
  pid_t pid = 0;
  if (posix_spawnp(&pid, "dot", nullptr, nullptr, argv, environ) != 0) return false;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace

// report.scene_graph: each G* and each validation drawn with Graphviz, for the report folder.
class SceneGraphReport : public Stage {
 public:
  static constexpr Input<msg::UnifiedSceneGraph> kGraph{"graph"};
  static constexpr Input<msg::ValidationReport> kReport{"report"};

  struct Settings {
    std::string out;
    bool png = true;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required("out", &Settings::out, "report folder (created)");
    b.param("png", &Settings::png, "render PNGs with Graphviz's dot (the .dot files are kept either way)");
  }

  static Contract contract() {
    Contract c("Writes every G* (graphs/step_K.dot) and every validation (validations/N_step_K.dot: the plan's objects, the observed "
               "relations, wrong results in red, missing expected relations dashed) as Graphviz files, and renders them to PNG with `dot` "
               "when Graphviz is installed. Run it with `sync: any`.");
    c.input(kGraph, "G* of each sweep");
    c.optional_input(kReport, "diff's validation reports");
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    out_ = s.out;
    png_ = s.png;
    std::error_code ec;
    std::filesystem::create_directories(out_ + "/graphs", ec);
    std::filesystem::create_directories(out_ + "/validations", ec);
    if (ec) return Status::error(out_ + ": cannot create the report folder: " + ec.message());
    return Status::ok();
  }

  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      const auto g = ctx.get(kGraph);
      std::ostringstream d;
      d << "digraph G {\n  label=\"G* after step " << g->step << "\"; labelloc=t; node [shape=box, style=rounded];\n";
      for (const auto& n : g->nodes) d << "  \"" << dot_escape(n.name) << "\" [label=\"" << dot_escape(n.name) << "\\n" << dot_escape(n.class_name) << "\"];\n";
      for (const auto& e : g->edges) {
        if (e.relation == "next_to" && e.subject > e.object) continue;  // symmetric: draw once
        d << "  \"" << dot_escape(e.subject) << "\" -> \"" << dot_escape(e.object) << "\" [label=\"" << dot_escape(e.relation) << "\"" << (e.relation == "next_to" ? ", dir=none, color=gray50" : "") << "];\n";
      }
      d << "}\n";
      write(ctx, out_ + "/graphs/step_" + std::to_string(g->step), d.str());
    }
    if (ctx.has(kReport.name) && ctx.fresh(kReport.name)) {
      const auto r = ctx.get(kReport);
      std::set<std::tuple<std::string, std::string, std::string>> wrong;
      for (const auto& w : r->wrong_results) wrong.emplace(w.subject, w.relation, w.object);
      std::ostringstream d;
      d << "digraph V {\n  label=\"" << (r->final_validation ? "final validation" : "validation") << " at step " << r->step << ": "
        << (r->success ? "ok" : "failure") << "\"; labelloc=t; node [shape=box, style=rounded];\n";
      for (const auto& n : r->objects) d << "  \"" << dot_escape(n.name) << "\"" << (n.id == 0 ? " [style=\"rounded,dashed\"]" : "") << ";\n";
      for (const auto& e : r->observed) {
        if (e.relation == "next_to" && e.subject > e.object) continue;
        const bool w = wrong.count({e.subject, e.relation, e.object}) > 0;
        d << "  \"" << dot_escape(e.subject) << "\" -> \"" << dot_escape(e.object) << "\" [label=\"" << dot_escape(e.relation) << (w ? " (wrong)" : "") << "\""
          << (w ? ", color=red, fontcolor=red, penwidth=2" : e.relation == "next_to" ? ", dir=none, color=gray60" : "") << "];\n";
      }
      for (const auto& f : r->fail_reasons) {
        d << "  \"" << dot_escape(f.subject) << "\" -> \"" << dot_escape(f.object) << "\" [label=\"not " << dot_escape(f.relation)
          << "\", style=dashed, color=red, fontcolor=red];\n";
      }
      d << "}\n";
      write(ctx, out_ + "/validations/" + std::to_string(++validations_) + "_step_" + std::to_string(r->step), d.str());
    }
    return Status::ok();
  }

 private:
  void write(Context& ctx, const std::string& base, const std::string& text) {
    {
      std::ofstream f(base + ".dot");
      f << text;
      if (!f) {
        ctx.log_warn(base + ".dot: cannot write");
        return;
      }
    }
    ctx.count("dot_files");
    if (!png_ || dot_missing_) return;
    if (run_dot(base + ".dot", base + ".png")) {
      ctx.count("png_files");
    } else {
      dot_missing_ = true;
      ctx.log_warn("Graphviz's dot did not run (apt-get install graphviz); keeping the .dot files only");
    }
  }

  std::string out_;
  bool png_ = true;
  bool dot_missing_ = false;
  int validations_ = 0;
};

}  // namespace sgflow::diff

SGFLOW_PLUGIN("sgflow_diff", sgflow::stage_type<sgflow::diff::DiffStage>("diff.validate"),
              sgflow::stage_type<sgflow::diff::SceneGraphReport>("report.scene_graph"))
