#include "labeling/scan_input.h"

#include <algorithm>

#include "core/error.h"
#include "keypose/data/frame_ids.h"
#include "keypose/data/tod_io.h"

namespace kp::label {

const ScanFrame* ScanInput::find(const std::string& id) const {
  for (const auto& f : frames)
    if (f.id == id) return &f;
  return nullptr;
}

ScanInput read_scan(const fs::path& dir) {
  KP_REQUIRE(fs::is_directory(dir), dir.string(), ": not a folder");
  ScanInput s;
  s.dir = dir;
  const fs::path params = dir / "data_params.pbtxt";
  KP_REQUIRE(fs::exists(params), params.string(), ": missing; the scan folder needs the camera's data_params.pbtxt");
  s.camera = tod::read_data_params(params).camera;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (f.size() > 6 && f.compare(f.size() - 6, 6, "_L.png") == 0) {
      const std::string id = f.substr(0, f.size() - 6);
      const fs::path right = dir / (id + "_R.png");
      KP_REQUIRE(fs::exists(right), right.string(), ": missing (every left image needs its right image)");
      s.frames.push_back({id, e.path(), right});
    }
  }
  std::sort(s.frames.begin(), s.frames.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  KP_REQUIRE(!s.frames.empty(), dir.string(), ": no stereo pairs (NNNNNN_L.png and NNNNNN_R.png)");
  std::vector<std::string> ids;
  for (const auto& f : s.frames) ids.push_back(f.id);
  tod::check_frame_ids(dir, ids);
  return s;
}

}  // namespace kp::label
