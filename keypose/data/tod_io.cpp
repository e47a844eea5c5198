#include "keypose/data/tod_io.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"
#include "keypose/data/frame_ids.h"
#include "keypose/data/image_io.h"
#include "keypose/proto/tod.pb.h"

namespace kp::tod {

namespace {

// Collects TextFormat's messages as "file:line:column: message".
class Collector : public google::protobuf::io::ErrorCollector {
 public:
  explicit Collector(std::string file) : file_(std::move(file)) {}
  void AddError(int line, google::protobuf::io::ColumnNumber col, const std::string& msg) override {
    if (first_.empty()) first_ = detail::concat(file_, ":", line + 1, ":", col + 1, ": ", msg);
  }
  void AddWarning(int, google::protobuf::io::ColumnNumber, const std::string&) override {}
  const std::string& first() const { return first_; }

 private:
  std::string file_;
  std::string first_;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  KP_REQUIRE(in, p.string(), ": cannot open (missing or unreadable)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <class Message>
Message parse(const fs::path& p) {
  const std::string text = read_text(p);
  Message m;
  Collector errors(p.string());
  google::protobuf::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text, &m))
    throw Error(errors.first().empty() ? p.string() + ": malformed text protobuf"
                                       : errors.first() + " (malformed or truncated text protobuf)");
  return m;
}

void write_text_atomically(const fs::path& p, const std::string& text) {
  write_atomically(p, [&](std::ostream& out) { out << text; });
}

CameraModel camera_from(const pb::Camera& c, const std::string& where) {
  for (const float v : {c.fx(), c.fy(), c.cx(), c.cy(), c.baseline(), c.resx(), c.resy()})
    KP_REQUIRE(std::isfinite(v), where, ": camera holds ", v, "; every camera value must be a finite number");
  KP_REQUIRE(c.resx() >= 0 && c.resx() <= 65536 && c.resy() >= 0 && c.resy() <= 65536, where, ": camera resx ",
             c.resx(), " and resy ", c.resy(), " must be image sizes (0-65536 px)");
  KP_REQUIRE(c.fx() > 0 && c.fy() > 0, where, ": camera fx ", c.fx(), ", fy ", c.fy(), " must be positive");
  KP_REQUIRE(c.baseline() > 0, where, ": camera baseline ", c.baseline(),
             " must be positive: the distance between the stereo cameras in metres, from their calibration");
  return {c.fx(), c.fy(), c.cx(), c.cy(), c.baseline(), static_cast<int>(c.resx()), static_cast<int>(c.resy())};
}

pb::Camera camera_to(const CameraModel& c) {
  pb::Camera p;
  p.set_fx(static_cast<float>(c.fx));
  p.set_fy(static_cast<float>(c.fy));
  p.set_cx(static_cast<float>(c.cx));
  p.set_cy(static_cast<float>(c.cy));
  p.set_baseline(static_cast<float>(c.baseline));
  p.set_resx(static_cast<float>(c.resx));
  p.set_resy(static_cast<float>(c.resy));
  return p;
}

View view_from(const pb::Target& t, const std::string& where) {
  KP_REQUIRE(t.has_transform() && t.transform().element_size() == 16, where, ": transform must have 16 elements, has ",
             t.has_transform() ? t.transform().element_size() : 0);
  KP_REQUIRE(t.has_camera(), where, ": camera is missing");
  View v;
  for (int i = 0; i < 16; ++i) v.world_to_camera(i / 4, i % 4) = t.transform().element(i);
  v.camera = camera_from(t.camera(), where);
  for (const auto& k : t.keypoints()) v.keypoints.push_back({k.u(), k.v(), k.z(), k.visible() > 0.5f});
  return v;
}

pb::Target view_to(const View& v) {
  pb::Target t;
  for (int i = 0; i < 16; ++i) t.mutable_transform()->add_element(static_cast<float>(v.world_to_camera(i / 4, i % 4)));
  *t.mutable_camera() = camera_to(v.camera);
  for (const auto& k : v.keypoints) {
    auto* p = t.add_keypoints();
    p->set_u(static_cast<float>(k.u));
    p->set_v(static_cast<float>(k.v));
    p->set_x(static_cast<float>(v.camera.resx ? k.u / v.camera.resx : 0.0));
    p->set_y(static_cast<float>(v.camera.resy ? k.v / v.camera.resy : 0.0));
    p->set_z(static_cast<float>(k.z));
    p->set_visible(k.visible ? 1.0f : 0.0f);
  }
  return t;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool is_sequence_dir(const fs::path& dir) {
  if (fs::exists(dir / "data_params.pbtxt")) return true;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && ends_with(e.path().filename().string(), "_L.pbtxt")) return true;
  return false;
}

void check_keypoint_count(const View& v, int num_kp, const std::string& where) {
  KP_REQUIRE(static_cast<int>(v.keypoints.size()) == num_kp, where, " has ", v.keypoints.size(),
             " keypoints but data_params.pbtxt says num_kp: ", num_kp);
}

}  // namespace

Eigen::Vector2d View::centroid() const {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& k : keypoints) c += Eigen::Vector2d(k.u, k.v);
  return c / static_cast<double>(std::max<std::size_t>(keypoints.size(), 1));
}

Eigen::Vector3d View::camera_point(std::size_t i) const {
  const auto& k = keypoints.at(i);
  return camera.uvd_to_xyz({k.u, k.v, camera.disparity(k.z)});
}

Eigen::Vector3d View::world_point(std::size_t i) const {
  return apply(invert_transform(world_to_camera), camera_point(i));
}

FrameLabels read_labels(const fs::path& p) {
  const auto m = parse<pb::KeyTargets>(p);
  const std::string where = p.string();
  KP_REQUIRE(m.has_kp_target(), where, ": no kp_target (empty or not a KeyTargets file)");
  FrameLabels l;
  l.kp_target = view_from(m.kp_target(), where + " kp_target");
  for (int i = 0; i < m.proj_targets_size(); ++i)
    l.proj_targets.push_back(view_from(m.proj_targets(i), detail::concat(where, " proj_targets[", i, "]")));
  l.mirrored = m.mirrored();
  return l;
}

DataParams read_data_params(const fs::path& p) {
  // A frame's labels given where the camera goes: say which file that is and where the camera is.
  if (p.filename().string() != "data_params.pbtxt" && fs::is_regular_file(p) &&
      read_text(p).find("kp_target") != std::string::npos)
    throw Error(detail::concat(p.string(), " is a frame's labels (NNNNNN_L.pbtxt, KeyTargets), not the camera: give ",
                               "the sequence's data_params.pbtxt (", (p.parent_path() / "data_params.pbtxt").string(),
                               ")"));
  const auto m = parse<pb::DataParams>(p);
  const std::string where = p.string();
  KP_REQUIRE(m.resx() > 0 && m.resy() > 0, where, ": resx ", m.resx(), " and resy ", m.resy(), " must be positive");
  KP_REQUIRE(m.num_kp() > 0, where, ": num_kp ", m.num_kp(), " must be positive");
  KP_REQUIRE(m.has_camera(), where, ": camera is missing");
  return {m.resx(), m.resy(), m.num_kp(), camera_from(m.camera(), where)};
}

void write_labels(const fs::path& p, const FrameLabels& l) {
  pb::KeyTargets m;
  *m.mutable_kp_target() = view_to(l.kp_target);
  for (const auto& v : l.proj_targets) *m.add_proj_targets() = view_to(v);
  if (l.mirrored) m.set_mirrored(true);
  std::string text;
  google::protobuf::TextFormat::PrintToString(m, &text);
  write_text_atomically(p, text);
}

void write_data_params(const fs::path& p, const DataParams& d) {
  pb::DataParams m;
  m.set_resx(d.resx);
  m.set_resy(d.resy);
  m.set_num_kp(d.num_kp);
  *m.mutable_camera() = camera_to(d.camera);
  std::string text;
  google::protobuf::TextFormat::PrintToString(m, &text);
  write_text_atomically(p, text);
}

void write_sequence_object(const fs::path& dir, const std::string& object) {
  KP_REQUIRE(!object.empty(), dir.string(), ": an empty object name");
  write_text_atomically(dir / "sequence.json", nlohmann::json{{"object", object}}.dump(2) + "\n");
}

namespace {
// The folder as an absolute path without a trailing separator ("a/b/" -> "/.../a/b").
fs::path normal_folder(const fs::path& dir) {
  fs::path norm = fs::absolute(dir).lexically_normal();
  return norm.filename().empty() ? norm.parent_path() : norm;
}
}  // namespace

std::string scan_object_name(const fs::path& scan_dir) { return normal_folder(scan_dir).filename().string(); }

Sequence read_sequence(const fs::path& dir, Labels labels) {
  KP_REQUIRE(fs::is_directory(dir), dir.string(), ": not a folder");
  Sequence s;
  s.dir = dir;
  const fs::path norm = normal_folder(dir);
  s.name = norm.filename().string();
  s.object = norm.parent_path().filename().string();
  if (const fs::path named = dir / "sequence.json"; fs::exists(named)) {
    const nlohmann::json j = read_json_file(named, "the sequence's object name");
    KP_REQUIRE(
        j.is_object() && j.contains("object") && j["object"].is_string() && !j["object"].get<std::string>().empty(),
        named.string(), ": expected {\"object\": \"<name>\"}");
    s.object = j["object"].get<std::string>();
  }
  const fs::path params = dir / "data_params.pbtxt";
  KP_REQUIRE(fs::exists(params), params.string(), ": missing (every TOD sequence folder has one)");
  s.params = read_data_params(params);

  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (e.is_regular_file() && (ends_with(f, "_L.png") || ends_with(f, "_L.pbtxt")))
      ids.push_back(f.substr(0, f.rfind("_L.")));
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  KP_REQUIRE(!ids.empty(), dir.string(),
             ": no frames (expected NNNNNN_L.png with NNNNNN_R.png and their .pbtxt labels)");
  check_frame_ids(dir, ids);
  // A folder of raw pairs where labels are needed: one message for the folder, with the way on.
  if (labels == Labels::required &&
      std::none_of(ids.begin(), ids.end(), [&](const std::string& id) { return fs::exists(dir / (id + "_L.pbtxt")); }))
    throw Error(detail::concat(dir.string(), ": its ", ids.size(), " frame(s) have no labels (", ids.front(),
                               "_L.pbtxt and the others are missing): training and evaluation need labelled frames "
                               "(keypose label writes them); keypose predict --data predicts on unlabelled pairs"));
  for (const auto& id : ids) {
    Frame f;
    f.id = id;
    f.left_image = dir / (id + "_L.png");
    f.right_image = dir / (id + "_R.png");
    f.left_labels_file = dir / (id + "_L.pbtxt");
    f.right_labels_file = dir / (id + "_R.pbtxt");
    f.labelled = labels == Labels::required || fs::exists(f.left_labels_file) || fs::exists(f.right_labels_file);
    for (const auto* p : {&f.left_image, &f.right_image})
      KP_REQUIRE(fs::exists(*p), p->string(), ": missing (frame ", id, " needs left and right PNG)");
    if (fs::exists(dir / (id + "_mask.png"))) f.mask = dir / (id + "_mask.png");
    if (fs::exists(dir / (id + "_border.png"))) f.border = dir / (id + "_border.png");
    if (!f.labelled) {
      f.left_labels_file.clear();
      f.right_labels_file.clear();
      s.frames.push_back(std::move(f));
      continue;
    }
    for (const auto* p : {&f.left_labels_file, &f.right_labels_file})
      KP_REQUIRE(fs::exists(*p), p->string(), ": missing (frame ", id, " needs left and right PNG and pbtxt)");
    f.left = read_labels(f.left_labels_file);
    f.right = read_labels(f.right_labels_file);
    const int n = s.params.num_kp;
    check_keypoint_count(f.left.kp_target, n, f.left_labels_file.string() + " kp_target");
    check_keypoint_count(f.right.kp_target, n, f.right_labels_file.string() + " kp_target");
    for (std::size_t i = 0; i < f.left.proj_targets.size(); ++i)
      check_keypoint_count(f.left.proj_targets[i], n,
                           detail::concat(f.left_labels_file.string(), " proj_targets[", i, "]"));
    s.frames.push_back(std::move(f));
  }
  return s;
}

std::size_t Dataset::frame_count() const {
  std::size_t n = 0;
  for (const auto& s : sequences) n += s.frames.size();
  return n;
}

Dataset read_dataset(const std::vector<fs::path>& roots, Labels labels) {
  Dataset d;
  for (const auto& root : roots) {
    KP_REQUIRE(fs::exists(root), root.string(), ": no such folder");
    std::vector<fs::path> dirs;
    if (fs::is_directory(root) && is_sequence_dir(root)) {
      dirs.push_back(root);
    } else if (fs::is_directory(root)) {
      for (const auto& e : fs::recursive_directory_iterator(root, fs::directory_options::follow_directory_symlink))
        if (e.is_directory() && is_sequence_dir(e.path())) dirs.push_back(e.path());
    } else {
      throw Error(root.string() + ": not a folder");
    }
    std::sort(dirs.begin(), dirs.end());
    KP_REQUIRE(!dirs.empty(), root.string(),
               ": no TOD sequences found (expected folders like <object>/texture_<T>_pose_<P>/ holding "
               "data_params.pbtxt and NNNNNN_L.png, NNNNNN_R.png, NNNNNN_L.pbtxt, NNNNNN_R.pbtxt)");
    for (const auto& dir : dirs) {
      try {
        d.sequences.push_back(read_sequence(dir, labels));
      } catch (const Error& e) { d.problems.push_back(e.what()); }
    }
  }
  if (d.sequences.empty()) {
    std::string list;
    for (const auto& p : d.problems) list += "\n  " + p;
    throw Error("no loadable TOD sequence; problems:" + list);
  }
  return d;
}

namespace {

StereoImages load_pair(const Sequence& seq, const fs::path& left, const fs::path& right) {
  StereoImages im;
  im.left = read_image(left, ImageMode::color, "the left image");
  im.right = read_image(right, ImageMode::color, "the right image");
  KP_REQUIRE(im.left.size() == im.right.size(), right.string(), ": ", im.right.cols, "x", im.right.rows,
             " differs from the left image's ", im.left.cols, "x", im.left.rows);
  KP_REQUIRE(im.left.cols == seq.params.resx && im.left.rows == seq.params.resy, left.string(), ": ", im.left.cols, "x",
             im.left.rows, " differs from data_params.pbtxt's ", seq.params.resx, "x", seq.params.resy);
  return im;
}

}  // namespace

StereoImages load_images(const Sequence& seq, const Frame& frame) {
  return load_pair(seq, frame.left_image, frame.right_image);
}

std::optional<StereoImages> load_object_free_images(const Sequence& seq, const Frame& frame) {
  const fs::path dir = seq.dir / kObjectFreeFolder;
  const fs::path left = dir / (frame.id + "_L.png"), right = dir / (frame.id + "_R.png");
  if (!fs::exists(left)) return std::nullopt;
  KP_REQUIRE(fs::exists(right), left.string(), ": its right image ", right.string(), " is missing");
  return load_pair(seq, left, right);
}

void write_image(const fs::path& path, const cv::Mat& image) {
  const fs::path tmp = path.parent_path() / (".tmp-" + path.filename().string());  // keeps the extension
  bool ok = false;
  if (is_exr_path(path)) prepare_exr_codec();
  try {
    ok = cv::imwrite(tmp.string(), image);
  } catch (const cv::Exception& e) {
    throw Error(detail::concat(path.string(), ": cannot write the image (", e.what(), ")"));
  }
  KP_REQUIRE(ok, path.string(), ": cannot write the image (folder missing or unwritable, or unknown extension)");
  commit_file(tmp, path);
}

}  // namespace kp::tod
