// Progress of long work on stderr: on a terminal, one line redrawn in place with a bar and the
// ETA; otherwise (logs, CI) a plain line at most every 10% or 30 s. Quiet prints nothing.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace kp::app {

std::string format_duration(double seconds);

class Progress {
 public:
  Progress(std::string label, bool quiet);
  ~Progress();
  // detail: what to show after the bar ("loss 0.031, 812 samples/s"); eta_s < 0: estimate it.
  void update(std::int64_t done, std::int64_t total, const std::string& detail, double eta_s = -1);
  void finish(const std::string& detail);
  // A message between progress lines.
  void note(const std::string& text);

 private:
  std::string label_;
  bool quiet_, tty_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_print_;
  int last_decile_ = -1;
  std::int64_t last_done_ = -1;  // a repeated count is not printed twice
};

}  // namespace kp::app
