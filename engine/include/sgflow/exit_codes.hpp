// sgflow/exit_codes.hpp: the exit statuses of `sgflow` and of every `sgflow-NAME` tool, and small
// header-only helpers for tools whose command line is parsed with CLI11 (CLI11 itself is not included:
// the helpers are templates over its App and ParseError types).
//
//   0    success
//   1    invalid input (a file that is missing or does not parse, an invalid graph) or a failed run
//   2    usage error: unknown command or option, missing or malformed argument
//   130  interrupted (SIGINT or SIGTERM; what was done so far is reported)
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sgflow::exit_code {

inline constexpr int kOk = 0;
inline constexpr int kFailed = 1;
inline constexpr int kUsage = 2;
inline constexpr int kInterrupted = 130;

/// The footer every `--help` ends with.
inline constexpr const char* kHelpFooter =
    "Exit status: 0 success, 1 invalid input or failed run, 2 usage error (unknown command or option, bad argument), "
    "130 interrupted (SIGINT).";

}  // namespace sgflow::exit_code

namespace sgflow {

/// The `max_count` candidates closest to `word` by edit distance (a candidate that starts with the
/// word's first three letters counts as close), best first, ties in the candidates' order.
inline std::vector<std::string> closest_words(std::string_view word, const std::vector<std::string>& candidates,
                                              std::size_t max_count = 3) {
  auto distance = [](std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0u : 1u)});
        diagonal = up;
      }
    }
    return row[b.size()];
  };
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& c : candidates) {
    std::size_t d = distance(word, c);
    if (word.size() >= 3 && c.rfind(word.substr(0, 3), 0) == 0) d = std::min<std::size_t>(d, 1);
    scored.emplace_back(d, c);
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (const auto& s : scored) {
    if (out.size() == max_count) break;
    out.push_back(s.second);
  }
  return out;
}

/// Puts the exit-status footer on `app` and on every subcommand below it (CLI::App).
template <class App>
void state_exit_codes(App& app) {
  const std::string current = app.get_footer();
  app.footer(current.empty() ? std::string(exit_code::kHelpFooter) : current + "\n" + exit_code::kHelpFooter);
  for (auto* sub : app.get_subcommands([](const auto*) { return true; })) state_exit_codes(*sub);
}

/// What a tool returns for a CLI11 parse error: prints it as CLI11 does, then 0 for --help and
/// --version, 2 for everything else (CLI11's own codes, 105-109, are not used).
template <class App, class ParseError>
int usage_exit(App& app, const ParseError& e) {
  return app.exit(e) == 0 ? exit_code::kOk : exit_code::kUsage;
}

/// For a tool with subcommands: when argv[1] names none of them (and is no option), prints
/// "PROGRAM: unknown command 'x'; closest: a, b (PROGRAM --help lists them)" and returns true; the
/// caller exits with exit_code::kUsage. `extra` lists further valid names.
template <class App>
bool unknown_command(App& app, int argc, char** argv, const std::string& program, const std::vector<std::string>& extra = {}) {
  if (argc < 2 || argv[1][0] == '-' || argv[1][0] == '\0') return false;
  std::vector<std::string> names = extra;
  for (const auto* sub : app.get_subcommands([](const auto*) { return true; })) names.push_back(sub->get_name());
  const std::string word = argv[1];
  if (std::find(names.begin(), names.end(), word) != names.end()) return false;
  const auto close = closest_words(word, names);
  std::string list;
  for (const auto& c : close) list += (list.empty() ? "" : ", ") + c;
  std::fprintf(stderr, "%s: unknown command '%s'%s (%s --help lists them)\n", program.c_str(), word.c_str(),
               list.empty() ? "" : ("; closest: " + list).c_str(), program.c_str());
  return true;
}

}  // namespace sgflow
