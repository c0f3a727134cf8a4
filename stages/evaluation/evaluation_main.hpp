// The end of every family evaluation's main() (sgflow-eval-NAME): the exit-status footer on every
// --help, "unknown command" with the closest names for a tool with subcommands, a parse error as a usage
// error (2), and an exception from the run as a failure (1) that names the command. SIGINT
// (interrupt.hpp): the run stops between units of work, so the family's loops check interrupted() and
// print the table of what they measured; run_main then marks it as partial and exits 130. A second
// SIGINT, or one while the command line is parsed, exits 130 at once.
#pragma once

#include "interrupt.hpp"

#include <sgflow/exit_codes.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

namespace sgflow::evaluation {

template <class Run>
int run_main(CLI::App& app, int argc, char** argv, Run run) {
  install_interrupt_handler(app.get_name());
  state_exit_codes(app);
  const bool has_subcommands = !app.get_subcommands([](const CLI::App*) { return true; }).empty();
  if (has_subcommands && unknown_command(app, argc, argv, app.get_name())) return exit_code::kUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return usage_exit(app, e);
  }
  try {
    stop_between_units();
    const int rc = run();
    return interrupted() ? interrupted_exit() : rc;
  } catch (const Interrupted&) {
    return interrupted_exit();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", app.get_name().c_str(), e.what());
    return exit_code::kFailed;
  }
}

}  // namespace sgflow::evaluation
