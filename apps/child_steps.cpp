#include "apps/child_steps.h"

#include <fstream>
#include <optional>

#include "apps/child_process.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "keypose/checkpoint.h"

namespace kp::app {

namespace fs = std::filesystem;

namespace {

// The child's own error line, for the message (under --quiet nothing else of it was shown).
std::string last_error(const fs::path& log) {
  std::ifstream in(log);
  std::string line, found;
  while (std::getline(in, line))
    if (line.rfind("keypose: ", 0) == 0 && line.find("error") != std::string::npos) found = line.substr(9);
  return found.empty() ? "" : " (" + found + ")";
}
std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// What a marker writes in place of the folder's own path.
const std::string kOut = "<out>";

std::vector<std::string> words(const std::string& line) {
  std::vector<std::string> w;
  std::size_t begin = 0;
  while (begin <= line.size()) {
    const std::size_t end = std::min(line.find(' ', begin), line.size());
    w.push_back(line.substr(begin, end - begin));
    begin = end + 1;
  }
  return w;
}

// A marker written before markers were portable holds the folder's paths where it was then: it
// matches when one folder in place of every <out> of `portable` gives it.
bool same_from_earlier_place(const std::string& marker, const std::string& portable) {
  const std::vector<std::string> m = words(marker), p = words(portable);
  if (m.size() != p.size()) return false;
  std::optional<std::string> folder;
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (p[i].rfind(kOut, 0) != 0) {
      if (m[i] != p[i]) return false;
      continue;
    }
    const std::string rest = p[i].substr(kOut.size());
    if (m[i].size() <= rest.size() || m[i].compare(m[i].size() - rest.size(), rest.size(), rest) != 0) return false;
    const std::string at = m[i].substr(0, m[i].size() - rest.size());
    if (at.empty() || (folder && *folder != at)) return false;
    folder = at;
  }
  return true;
}

}  // namespace

std::string joined(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) s += (s.empty() ? "" : " ") + a;
  return s;
}

std::string ChildSteps::portable(const std::string& key) const {
  std::string folder = out_.string();
  while (folder.size() > 1 && folder.back() == '/') folder.pop_back();
  std::vector<std::string> w = words(key);
  std::string s;
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] == folder || w[i].rfind(folder + "/", 0) == 0) w[i] = kOut + w[i].substr(folder.size());
    s += (i ? " " : "") + w[i];
  }
  return s;
}

ChildSteps::ChildSteps(std::string command, fs::path out, std::string device, bool lenient, bool quiet, int total,
                       std::FILE* say)
    : command_(std::move(command)),
      out_(std::move(out)),
      device_(std::move(device)),
      lenient_(lenient),
      quiet_(quiet),
      total_(total),
      say_(say),
      exe_(self_executable()) {
  fs::create_directories(out_ / ".steps");
  fs::create_directories(out_ / "logs");
}

void ChildSteps::run(const std::string& name, const std::string& title, std::vector<std::string> args,
                     const std::vector<fs::path>& outputs, const std::string& resume, const std::string& resume_key,
                     bool continues) {
  ++number_;
  if (!device_.empty()) args.insert(args.begin(), {"--device", device_});
  if (lenient_) args.insert(args.begin(), "--lenient");
  const fs::path marker = out_ / ".steps" / (name + ".done");
  const fs::path log = out_ / "logs" / (name + ".log");
  const std::string key = joined(args);
  const auto same = [&](const fs::path& file, const std::string& what) {
    if (!fs::exists(file)) return false;
    const std::string held = portable(read_text(file)), expected = portable(what);
    return held == expected || same_from_earlier_place(held, expected);
  };
  std::fprintf(say_, "\n[%d/%d] %s\n", number_, total_, title.c_str());
  std::fflush(say_);
  if (!upstream_ran_ && same(marker, key)) {
    std::fprintf(say_, "      reused: finished by an earlier run (delete %s to redo it)\n", marker.string().c_str());
    return;
  }
  fs::remove(marker);
  const fs::path started = out_ / ".steps" / (name + ".started");
  const bool can_resume = !resume.empty() && !upstream_ran_ && !outputs.empty() &&
                          fs::exists(checkpoint_file(outputs[0], "model.json")) && same(started, resume_key);
  const bool can_continue = continues && !upstream_ran_ && same(started, key);
  if (!can_resume && !can_continue)
    for (const auto& p : outputs) fs::remove_all(p);
  if (can_continue) std::fprintf(say_, "      continuing the interrupted run\n");
  std::vector<std::string> full = args;
  if (can_resume) {
    full.push_back(resume);
    std::fprintf(say_, "      resuming from the checkpoint in %s\n", outputs[0].string().c_str());
  }
  std::fprintf(say_, "      $ keypose %s\n      log: %s\n", joined(full).c_str(), log.string().c_str());
  std::fflush(say_);
  if (!resume.empty() || continues)
    write_atomically(started, [&](std::ostream& o) { o << portable(continues ? key : resume_key); });
  const int rc = run_logged(exe_, full, log, quiet_);
  if (rc != 0)
    throw Error(detail::concat(command_, " step ", number_, " (", name, ": ", title, ") failed with exit status ", rc,
                               last_error(log), "; its log is ", log.string(), ". Fix the cause and run the ", command_,
                               " again: finished steps are reused."));
  write_atomically(marker, [&](std::ostream& o) { o << portable(key); });
  upstream_ran_ = true;
}

}  // namespace kp::app
