// SIGINT for the long commands (sgflow eval NAME, the families' sgflow-eval-NAME, sgflow train, sgflow
// dataset): one handler, one flag. A command that can stop between units of work (an episode, a task, a
// seed, an epoch) says so with stop_between_units() (or runs its loop inside interruptible()); its loop
// checks interrupted() between units. The first SIGINT then only sets the flag and says so on stderr: the
// unit under way finishes, the command prints what it measured, marked as partial by interrupted_exit(),
// or keeps what is complete, and exits 130. A SIGINT before stop_between_units(), or a second one, ends
// the process at once with 130. stdout is line-buffered, so every line printed so far is out.
//
//   int main(...) {
//     sgflow::evaluation::install_interrupt_handler("sgflow eval foo");
//     sgflow::evaluation::stop_between_units();
//     for (...) { if (sgflow::evaluation::interrupted()) break; ...one unit... }
//     ...print the table...
//     return sgflow::evaluation::interrupted() ? sgflow::evaluation::interrupted_exit() : 0;
//   }
//
// Family evaluations get all of it from run_main (evaluation_main.hpp): they only check interrupted().
// Header only (sgflow_evaluation is an interface library); each program has its own flag.
#pragma once

#include <sgflow/exit_codes.hpp>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <string_view>

#include <unistd.h>

namespace sgflow::evaluation {

namespace interrupt_detail {
inline volatile std::sig_atomic_t g_count = 0;     // SIGINTs received
inline volatile std::sig_atomic_t g_graceful = 0;  // the command stops between units of work
// Prepared before the handler is installed: the handler only write()s them.
inline char g_now_text[160] = "\ninterrupted\n";
inline std::size_t g_now_size = 13;
inline char g_graceful_text[400] = "\nSIGINT received: finishing this step (again to quit at once)\n";
inline std::size_t g_graceful_size = 62;

inline void set_text(char* buffer, std::size_t capacity, std::size_t& size, std::initializer_list<std::string_view> parts) {
  size = 0;
  for (std::string_view part : parts) {
    const std::size_t n = std::min(part.size(), capacity - 1 - size);
    std::memcpy(buffer + size, part.data(), n);
    size += n;
  }
  buffer[size] = '\0';
}

inline void on_sigint(int) {
  g_count = g_count + 1;
  if (g_graceful == 0 || g_count > 1) {
    (void)!write(STDERR_FILENO, g_now_text, g_now_size);
    _exit(exit_code::kInterrupted);
  }
  (void)!write(STDERR_FILENO, g_graceful_text, g_graceful_size);
}
}  // namespace interrupt_detail

/// Installs the SIGINT handler, also when SIGINT was inherited ignored (a script's background job), and
/// makes stdout line-buffered. `program` names the command in its messages; `next` says what the first
/// SIGINT does once the command stops between units ("finishing this step, then printing what was
/// measured").
inline void install_interrupt_handler(std::string_view program,
                                      std::string_view next = "finishing this step, then printing what was measured") {
  using namespace interrupt_detail;
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  set_text(g_now_text, sizeof g_now_text, g_now_size, {"\n", program, ": interrupted\n"});
  set_text(g_graceful_text, sizeof g_graceful_text, g_graceful_size, {"\n", program, ": SIGINT received: ", next, " (again to quit at once)\n"});
  struct sigaction action {};
  action.sa_handler = on_sigint;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
}

/// From now on the first SIGINT lets the command finish its unit of work (`on`), or ends it at once (!on).
inline void stop_between_units(bool on = true) { interrupt_detail::g_graceful = on ? 1 : 0; }

/// Whether a SIGINT came: the loops stop before their next unit of work.
inline bool interrupted() { return interrupt_detail::g_count != 0; }

/// Thrown by check_interrupt() out of a callback (run_episodes' visitor) to end its loop.
struct Interrupted {};
inline void check_interrupt() {
  if (interrupted()) throw Interrupted{};
}

/// Runs `body` stopping between units; true when it was interrupted (the caller prints its partial table
/// and returns interrupted_exit()).
template <class F>
bool interruptible(F&& body) {
  stop_between_units();
  try {
    body();
  } catch (const Interrupted&) {
    return true;
  }
  return interrupted();
}

/// Marks the table printed above as partial; returns 130.
inline int interrupted_exit() {
  std::fflush(stderr);
  std::printf("(interrupted: the figures above cover only the part that ran)\n");
  std::fflush(stdout);
  return exit_code::kInterrupted;
}

}  // namespace sgflow::evaluation
