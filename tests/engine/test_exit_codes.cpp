// One exit-code scheme for `sgflow` and every `sgflow-NAME` tool (sgflow/exit_codes.hpp): the README's
// table is run as written, every command and subcommand answers a bad argument with 2 and states the
// scheme at the end of its --help.
#include <sgflow/exit_codes.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const fs::path kBin = fs::path(SGFLOW_BINARY).parent_path();

// Runs a command line (its first word is `sgflow` or `sgflow-NAME`, taken from the build's bin folder)
// in the source tree, as a user following the README would.
Result run(const std::string& command_line) {
  static int n = 0;
  static const fs::path tmp = sgflow::testing::scratch_dir("exit-codes");
  const auto out = tmp / ("out" + std::to_string(++n));
  const auto err = tmp / ("err" + std::to_string(n));
  const std::string command = "cd '" SGFLOW_SOURCE_DIR "' && PATH='" + kBin.string() + "':\"$PATH\" " + command_line + " >'" + out.string() +
                              "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

// The subcommands a CLI11 --help lists (the lines under "SUBCOMMANDS:").
std::vector<std::string> subcommands(const std::string& help) {
  std::vector<std::string> out;
  std::istringstream in(help);
  std::string line;
  bool listing = false;
  while (std::getline(in, line)) {
    if (line.rfind("SUBCOMMANDS:", 0) == 0 || line.rfind("Subcommands:", 0) == 0) {
      listing = true;
      continue;
    }
    if (!listing) continue;
    std::smatch m;
    if (std::regex_match(line, m, std::regex(R"(^  ([a-z][a-z0-9-]*)(\s.*)?$)"))) out.push_back(m[1]);
    else if (!line.empty() && line[0] != ' ') listing = false;
  }
  return out;
}

}  // namespace

// The README's table of exit codes, as written: every example command exits with its row's code.
TEST(ExitCodes, TheReadmeTableHolds) {
  const std::string readme = slurp(SGFLOW_SOURCE_DIR "/README.md");
  const auto at = readme.find("| exit status | meaning | for example |");
  ASSERT_NE(at, std::string::npos) << "README.md has no exit-code table";
  std::istringstream table(readme.substr(at));
  std::string line;
  std::getline(table, line);  // header
  std::getline(table, line);  // separator
  std::vector<int> codes;
  int examples = 0;
  while (std::getline(table, line) && line.rfind("|", 0) == 0) {
    std::smatch m;
    ASSERT_TRUE(std::regex_search(line, m, std::regex(R"(^\| (\d+) \|)"))) << line;
    const int code = std::stoi(m[1]);
    codes.push_back(code);
    const std::string examples_cell = line.substr(line.rfind('|', line.size() - 2));
    static const std::regex command_in_backquotes("`(sgflow[^`]*)`");
    for (std::sregex_iterator it(examples_cell.begin(), examples_cell.end(), command_in_backquotes), end; it != end; ++it) {
      const std::string command = (*it)[1];
      const Result r = run(command);
      EXPECT_EQ(r.code, code) << command << "\n" << r.err;
      ++examples;
    }
  }
  EXPECT_EQ(codes, (std::vector<int>{sgflow::exit_code::kOk, sgflow::exit_code::kFailed, sgflow::exit_code::kUsage,
                                     sgflow::exit_code::kInterrupted}));
  EXPECT_GE(examples, 6);
}

// Every command, and every subcommand of every sgflow-NAME tool: a bad option is a usage error (2),
// and --help ends with the scheme.
TEST(ExitCodes, EveryCommandAnswersABadArgumentWithTwoAndStatesTheScheme) {
  const Result top = run("sgflow --help");
  ASSERT_EQ(top.code, 0) << top.err;
  EXPECT_NE(top.out.find(sgflow::exit_code::kHelpFooter), std::string::npos) << top.out;
  std::vector<std::string> commands;
  for (const auto& c : subcommands(top.out)) commands.push_back("sgflow " + c);
  EXPECT_GE(commands.size(), 5u) << top.out;
  // The tools found beside sgflow (sgflow NAME runs sgflow-NAME), and their subcommands.
  std::vector<std::string> tools;
  for (const auto& e : fs::directory_iterator(kBin)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("sgflow-", 0) == 0) tools.push_back(name.substr(7));
  }
  std::sort(tools.begin(), tools.end());
  for (const char* expected : {"dataset", "eval", "plan", "sim", "train"}) {
    EXPECT_NE(std::find(tools.begin(), tools.end(), expected), tools.end()) << "sgflow-" << expected << " is not built";
  }
  for (const auto& tool : tools) {
    const Result help = run("sgflow " + tool + " --help");
    EXPECT_EQ(help.code, 0) << tool << ": " << help.err;
    EXPECT_NE(help.out.find("Exit status: 0 "), std::string::npos) << "sgflow " << tool << " --help states no exit codes:\n" << help.out;
    const auto subs = subcommands(help.out);
    if (subs.empty()) commands.push_back("sgflow " + tool);
    for (const auto& s : subs) commands.push_back("sgflow " + tool + " " + s);
    if (!subs.empty()) {
      const Result unknown = run("sgflow " + tool + " frobnicate");
      EXPECT_EQ(unknown.code, 2) << tool << ": " << unknown.err;
      EXPECT_NE(unknown.err.find("unknown command 'frobnicate'"), std::string::npos) << tool << ": " << unknown.err;
    }
  }
  for (const auto& command : commands) {
    const Result bad = run(command + " --no-such-option");
    EXPECT_EQ(bad.code, sgflow::exit_code::kUsage) << command << " --no-such-option\n" << bad.out << bad.err;
    // CLI11 reports a missing required argument before an unknown option.
    EXPECT_TRUE(bad.err.find("no-such-option") != std::string::npos || bad.err.find("is required") != std::string::npos)
        << command << ": the error names neither the option nor what is missing\n" << bad.err;
    const Result help = run(command + " --help");
    EXPECT_EQ(help.code, 0) << command << " --help\n" << help.err;
    EXPECT_NE(help.out.find("Exit status: 0 "), std::string::npos) << command << " --help states no exit codes:\n" << help.out;
    EXPECT_EQ(help.out.find(kBin.string()), std::string::npos) << command << " --help shows the build path:\n" << help.out;
  }
}
