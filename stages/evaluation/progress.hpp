// The progress line of the long evaluations, on stderr. On a terminal it rewrites one line ('\r') with
// the time elapsed and an estimate of the time left; anywhere else (a log file, a pipe) it prints plain
// lines instead: one when the first unit of work is done, then one every `period_s` seconds, so that
// piped logs are not glued together by carriage returns and a long run still shows it is alive.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include <unistd.h>

namespace sgflow::evaluation {

class Progress {
 public:
  explicit Progress(double period_s = 10.0) : tty_(isatty(2) != 0), period_s_(period_s), start_(Clock::now()) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() { clear(); }

  /// `done` of `total` units of `label` are finished (a new label restarts the clock of the estimate).
  void update(const std::string& label, std::size_t done, std::size_t total) {
    const auto now = Clock::now();
    if (label != label_) {
      if (!label_.empty()) {  // the first label counts from the start; a new one from now
        start_ = now;
        done_at_start_ = done;
      }
      label_ = label;
    }
    const double elapsed = seconds(now - start_);
    std::string line = label + ": " + std::to_string(done) + "/" + std::to_string(total) + " (" + duration(elapsed);
    const std::size_t progressed = done - done_at_start_;
    if (progressed > 0 && done < total) {
      line += ", about " + duration(elapsed * static_cast<double>(total - done) / static_cast<double>(progressed)) + " left";
    }
    line += ")";
    if (tty_) {
      if (shown_ && seconds(now - last_) < 0.2 && done < total) return;
      const std::size_t pad = line.size() < width_ ? width_ - line.size() : 0;
      std::fprintf(stderr, "\r%s%s", line.c_str(), std::string(pad, ' ').c_str());
      std::fflush(stderr);
      width_ = line.size();
      shown_ = true;
      last_ = now;
      return;
    }
    const bool first = !printed_ && done > 0;
    if (!first && !(printed_ && seconds(now - last_) >= period_s_)) return;
    std::fprintf(stderr, "%s\n", line.c_str());
    printed_ = true;
    last_ = now;
  }

  /// Removes the line from a terminal (before the results are printed); nothing otherwise.
  void clear() {
    if (tty_ && shown_) {
      std::fprintf(stderr, "\r%s\r", std::string(width_, ' ').c_str());
      std::fflush(stderr);
    }
    shown_ = false;
    width_ = 0;
  }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
  static std::string duration(double s) {
    char buffer[32];
    if (s < 60) std::snprintf(buffer, sizeof buffer, "%.0f s", s);
    else if (s < 3600) std::snprintf(buffer, sizeof buffer, "%d min %02d s", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
    else std::snprintf(buffer, sizeof buffer, "%d h %02d min", static_cast<int>(s) / 3600, static_cast<int>(s) % 3600 / 60);
    return buffer;
  }

  bool tty_;
  double period_s_;
  std::string label_;
  Clock::time_point start_, last_{};
  std::size_t done_at_start_ = 0;
  std::size_t width_ = 0;
  bool shown_ = false;
  bool printed_ = false;
};

}  // namespace sgflow::evaluation
