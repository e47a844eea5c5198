// keypose data inspect: what a TOD folder holds (sequences, frames, cameras, keypoints in pixels,
// camera and world coordinates), as text or JSON, and optionally a picture of the keypoints and
// the network's crops on the model-camera images.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/commands.h"
#include "apps/config_file.h"
#include "apps/keypoint_marks.h"
#include "core/error.h"
#include "keypose/data/image_io.h"
#include "keypose/data/sample.h"

namespace kp::app {

namespace {

struct InspectOptions {
  std::vector<std::string> paths;
  bool json = false;
  std::string show, config;
  int max_frames = 4;
};

nlohmann::json camera_json(const tod::CameraModel& c) {
  return {{"fx", c.fx},     {"fy", c.fy},    {"cx", c.cx}, {"cy", c.cy}, {"baseline", c.baseline},
          {"resx", c.resx}, {"resy", c.resy}};
}

nlohmann::json frame_json(const tod::Frame& f) {
  const tod::View& v = f.left.kp_target;
  nlohmann::json kps = nlohmann::json::array();
  for (std::size_t i = 0; i < v.keypoints.size(); ++i) {
    const auto& k = v.keypoints[i];
    const Eigen::Vector3d c = v.camera_point(i), w = v.world_point(i);
    kps.push_back({{"uvd", {k.u, k.v, v.camera.disparity(k.z)}},
                   {"camera_xyz", {c.x(), c.y(), c.z()}},
                   {"world_xyz", {w.x(), w.y(), w.z()}},
                   {"visible", k.visible}});
  }
  return {
      {"id", f.id}, {"keypoints", kps}, {"proj_targets", f.left.proj_targets.size()}, {"mirrored", f.left.mirrored}};
}

// Left | right model-camera images of a frame with keypoints and the two crops drawn on them.
cv::Mat draw_frame(const tod::Sequence& seq, const tod::Frame& f, const TrainConfig& cfg) {
  const tod::ModelFrame m = tod::load_model_frame(seq, f, cfg.model_camera);
  const tod::SampleResult s = tod::make_eval_sample(m, tod::crop_spec(cfg.model));
  cv::Mat canvas;
  cv::hconcat(m.left, m.right, canvas);
  const int w = m.left.cols;
  const auto& v = m.left_view;
  if (s.sample) {
    const auto& c = s.sample->crop;
    cv::rectangle(canvas, cv::Rect(c.left_x, c.top, c.width, c.height), cv::Scalar(0, 220, 0), 2);
    cv::rectangle(canvas, cv::Rect(w + c.right_x, c.top, c.width, c.height), cv::Scalar(0, 160, 255), 2);
  }
  std::vector<cv::Point2d> left, right;
  for (const auto& k : v.keypoints) {
    left.emplace_back(k.u, k.v);
    right.emplace_back(w + k.u - v.camera.disparity(k.z), k.v);
  }
  draw_numbered_points(canvas, left, 5);  // numbers away from the other keypoints: none overlap
  draw_numbered_points(canvas, right, 5);
  const std::string label = m.source + (s.sample ? "" : "  (dropped: " + s.dropped + ")");
  cv::putText(canvas, label, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  cv::putText(canvas, label, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return canvas;
}

void run_inspect(const InspectOptions& o, const GlobalOptions& g) {
  std::vector<tod::fs::path> roots(o.paths.begin(), o.paths.end());
  tod::Dataset d = tod::read_dataset(roots);
  // Each frame's images, checked without decoding (a truncated PNG once passed as problems: []).
  for (const auto& s : d.sequences)
    for (const auto& f : s.frames)
      for (const auto* image : {&f.left_image, &f.right_image})
        if (const std::string why = png_file_problem(*image, s.params.resx, s.params.resy); !why.empty())
          d.problems.push_back(image->string() + ": " + why);
  if (o.json) {
    nlohmann::json j;
    j["sequences"] = nlohmann::json::array();
    for (const auto& s : d.sequences) {
      nlohmann::json frames = nlohmann::json::array();
      for (const auto& f : s.frames) frames.push_back(frame_json(f));
      j["sequences"].push_back({{"path", s.dir.string()},
                                {"object", s.object},
                                {"name", s.name},
                                {"num_kp", s.params.num_kp},
                                {"resolution", {s.params.resx, s.params.resy}},
                                {"camera", camera_json(s.params.camera)},
                                {"frames", frames}});
    }
    j["frame_count"] = d.frame_count();
    j["problems"] = d.problems;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%zu sequence(s), %zu frame(s)\n", d.sequences.size(), d.frame_count());
    for (const auto& s : d.sequences) {
      const auto& c = s.params.camera;
      std::printf("\n%s  (object %s, %zu frames, %d keypoints, %dx%d)\n", s.dir.string().c_str(), s.object.c_str(),
                  s.frames.size(), s.params.num_kp, s.params.resx, s.params.resy);
      std::printf("  camera fx %.3f fy %.3f cx %.3f cy %.3f baseline %.4f m\n", c.fx, c.fy, c.cx, c.cy, c.baseline);
      for (const auto& f : s.frames) {
        const auto& v = f.left.kp_target;
        std::printf("  frame %s (%zu projection views)\n", f.id.c_str(), f.left.proj_targets.size());
        for (std::size_t i = 0; i < v.keypoints.size(); ++i) {
          const auto& k = v.keypoints[i];
          const Eigen::Vector3d cp = v.camera_point(i), wp = v.world_point(i);
          std::printf(
              "    kp %zu  uvd (%8.2f %8.2f %6.2f)  camera (%7.4f %7.4f %7.4f) m  world (%7.4f %7.4f %7.4f) m%s\n", i,
              k.u, k.v, v.camera.disparity(k.z), cp.x(), cp.y(), cp.z(), wp.x(), wp.y(), wp.z(),
              k.visible ? "" : "  (not visible)");
        }
      }
    }
    for (const auto& p : d.problems) std::fprintf(stderr, "problem: %s\n", p.c_str());
  }
  if (!o.show.empty()) {
    // The model camera and crop of the config given, else of the reference defaults.
    const TrainConfig cfg = o.config.empty() ? TrainConfig{} : read_config(o.config, g).config;
    std::vector<cv::Mat> rows;
    for (const auto& s : d.sequences)
      for (const auto& f : s.frames)
        if (static_cast<int>(rows.size()) < o.max_frames) rows.push_back(draw_frame(s, f, cfg));
    cv::Mat out;
    cv::vconcat(rows, out);
    tod::write_image(o.show, out);
    if (!o.json)
      std::printf("\nwrote %s (%d frame(s): keypoints, left crop green, right crop orange)\n", o.show.c_str(),
                  static_cast<int>(rows.size()));
  }
}

}  // namespace

void add_data_command(CLI::App& app, const GlobalOptions& global) {
  auto* data = app.add_subcommand("data", "TOD dataset tools");
  data->require_subcommand(1);
  auto o = std::make_shared<InspectOptions>();
  auto* inspect = data->add_subcommand("inspect", "Sequences, frames, cameras and keypoints of TOD folders");
  inspect->add_option("paths", o->paths, "Sequence folders, object folders or whole trees")
      ->required()
      ->check(CLI::ExistingDirectory);
  inspect->add_flag("--json", o->json, "Print JSON instead of text");
  inspect->add_option("--show", o->show, "Write a PNG of keypoints and crops on the model-camera images");
  inspect
      ->add_option("--config", o->config,
                   "Training config whose model camera and crop --show draws (default: the reference's)")
      ->check(CLI::ExistingFile);
  inspect->add_option("--max-frames", o->max_frames, "Frames in the --show picture")->check(CLI::Range(1, 64));
  inspect->callback([o, &global] { run_inspect(*o, global); });
}

}  // namespace kp::app
