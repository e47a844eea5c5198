#include "apps/progress.h"

#include <cstdio>
#include <cstdlib>
#include <unistd.h>

namespace kp::app {

std::string format_duration(double s) {
  char b[32];
  if (s < 60)
    std::snprintf(b, sizeof b, "%.0fs", s);
  else if (s < 3600)
    std::snprintf(b, sizeof b, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  else
    std::snprintf(b, sizeof b, "%dh%02dm", static_cast<int>(s) / 3600, static_cast<int>(s) % 3600 / 60);
  return b;
}

namespace {
// KEYPOSE_PROGRESS=tty: bars although stderr is a pipe (a parent such as `keypose demo` shows
// our output on its terminal).
bool forced_tty() {
  const char* e = std::getenv("KEYPOSE_PROGRESS");
  return e && std::string(e) == "tty";
}
}  // namespace

Progress::Progress(std::string label, bool quiet)
    : label_(std::move(label)),
      quiet_(quiet),
      tty_(isatty(fileno(stderr)) != 0 || forced_tty()),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() {
  if (drawn_ && tty_) std::fputc('\n', stderr);
}

void Progress::update(std::int64_t done, std::int64_t total, const std::string& detail, double eta_s) {
  if (quiet_ || done == last_done_) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double frac = total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 0;
  if (eta_s < 0) eta_s = frac > 0 ? elapsed * (1 - frac) / frac : 0;
  char head[96];
  std::snprintf(head, sizeof head, "%s %lld/%lld", label_.c_str(), static_cast<long long>(done),
                static_cast<long long>(total));
  const std::string tail =
      detail + (done < total ? ", ETA " + format_duration(eta_s) : ", " + format_duration(elapsed));
  if (tty_) {
    if (std::chrono::duration<double>(now - last_print_).count() < 0.1 && done < total) return;
    constexpr int kWidth = 24;
    const int fill = static_cast<int>(frac * kWidth);
    std::string bar(static_cast<std::size_t>(fill), '#');
    bar.resize(kWidth, '-');
    std::fprintf(stderr, "\r\033[K%s [%s] %3.0f%% %s", head, bar.c_str(), 100 * frac, tail.c_str());
    std::fflush(stderr);
    drawn_ = true;
  } else {
    const int decile = static_cast<int>(frac * 10);
    if (decile == last_decile_ && std::chrono::duration<double>(now - last_print_).count() < 30 && done < total) return;
    last_decile_ = decile;
    std::fprintf(stderr, "%s (%3.0f%%) %s\n", head, 100 * frac, tail.c_str());
  }
  last_print_ = now;
  last_done_ = done;
}

void Progress::finish(const std::string& detail) {
  if (quiet_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_ && drawn_) std::fputc('\n', stderr);
  drawn_ = false;
  std::fprintf(stderr, "%s done in %s%s%s\n", label_.c_str(), format_duration(elapsed).c_str(),
               detail.empty() ? "" : ": ", detail.c_str());
}

void Progress::note(const std::string& text) {
  if (quiet_) return;
  if (tty_ && drawn_) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "%s\n", text.c_str());
  last_print_ = std::chrono::steady_clock::time_point{};  // redraw the bar next update
  last_done_ = -1;
}

}  // namespace kp::app
