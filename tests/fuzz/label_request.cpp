// The labeling page's API requests: the body of POST /api/triangulate and /api/save as the server
// parses it, against a session on a small in-memory scan of three posed views.
#include "labeling/label_session.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

kp::label::LabelSession& session() {
  static kp::label::LabelSession* s = [] {
    kp::label::ScanInput scan;
    scan.dir = kp::fuzz::work_dir();
    scan.camera.fx = scan.camera.fy = 600;
    scan.camera.cx = 320;
    scan.camera.cy = 240;
    scan.camera.baseline = 0.12;
    scan.camera.resx = 640;
    scan.camera.resy = 480;
    kp::label::DetectReport poses;
    for (int i = 0; i < 3; ++i) {
      const std::string id = "00000" + std::to_string(i + 1);
      scan.frames.push_back({id, scan.dir / (id + "_L.png"), scan.dir / (id + "_R.png")});
      kp::label::FramePoses f;
      f.id = id;
      f.ok = true;
      f.world_to_left.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3 * (i - 1), Eigen::Vector3d::UnitY()).matrix();
      f.world_to_left.topRightCorner<3, 1>() = Eigen::Vector3d(0, 0, 0.6);
      poses.frames.push_back(f);
    }
    kp::label::SessionOptions o;
    o.clicks = kp::fuzz::work_dir() / "clicks.json";
    o.keypoints = 2;
    return new kp::label::LabelSession(scan, poses, {"000001", "000002", "000003"}, o);
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "request.json", [](const auto& p) {
    std::ifstream in(p, std::ios::binary);
    const std::string body((std::istreambuf_iterator<char>(in)), {});
    const nlohmann::json request = kp::label::parse_request_body("application/json", body);
    try {
      session().triangulate(request);
    } catch (const kp::Error&) {}
    nlohmann::json save = request;
    if (save.is_object()) {  // give the save a chance past its checks
      save["scan_id"] = session().scan_id();
      save["revision"] = session().session()["revision"];
    }
    session().save(save);
  });
}
