// keypose label: the labeling pipeline (labeling/): detect, select, serve (the clicking page),
// triangulate, propagate, mc, warp-depth, and run (detect + select [+ serve] + triangulate +
// propagate). Each step writes a JSON report into --out and prints a summary.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "apps/board_file.h"
#include "apps/commands.h"
#include "apps/json_file.h"
#include "apps/progress.h"
#include "core/error.h"
#include "keypose/data/cad.h"
#include "keypose/data/image_io.h"
#include "keypose/data/tod_io.h"
#include "labeling/label_server.h"
#include "labeling/monte_carlo.h"
#include "labeling/propagate.h"
#include "labeling/select.h"
#include "labeling/warp_depth.h"

namespace kp::app {

namespace {

namespace fs = std::filesystem;
using namespace kp::label;

struct LabelOptions {
  std::string scan, board, out, clicks, tod, cad, truth, depth, depth_camera, depth_pose_frame, output;
  std::string host = "127.0.0.1";
  int port = 8080;
  double flag_px = 4;
  bool serve = false;
  std::vector<double> depth_pose;
  int views = 6, min_tags = 3, threads = 0, trials = 10000, keypoints = 0;
  double threshold = 5, corner_px = 1.21, click_px = 2.28;
  std::vector<std::string> names;
  std::string object;  // the labelled sequence's object name (default: the scan folder's)
  bool no_stereo = false, overwrite = false, quiet = false;
  std::uint64_t seed = 1;
  const GlobalOptions* global = nullptr;  // the tool's options (--lenient for the board file)
};

nlohmann::json read_json(const fs::path& p, const char* what) {
  return read_json_file(p, detail::concat("; run `keypose label ", what, "` first (or give the right --out)"));
}

void write_json(const fs::path& p, const nlohmann::json& j) {
  fs::create_directories(p.parent_path());
  write_json_file(p, j);
}

Board board_for(const LabelOptions& o) {
  if (!o.board.empty()) return read_board_file(o.board, *o.global);
  const fs::path beside = fs::path(o.scan) / "board.yaml";
  KP_REQUIRE(fs::exists(beside), "no --board given and ", beside.string(), " does not exist; give the board file");
  return read_board_file(beside, *o.global);
}

fs::path clicks_path(const LabelOptions& o) {
  return o.clicks.empty() ? fs::path(o.out) / "clicks.json" : fs::path(o.clicks);
}
Clicks load_clicks(const LabelOptions& o, const ScanInput& scan) {
  const fs::path p = clicks_path(o);
  Clicks c = read_clicks(p);
  label::check_clicks_fit_scan(c, scan, p);
  return c;
}
fs::path tod_path(const LabelOptions& o) { return o.tod.empty() ? fs::path(o.out) / "sequence" : fs::path(o.tod); }

DetectReport run_detect(const LabelOptions& o, const ScanInput& scan) {
  const Board board = board_for(o);
  Progress progress("detect", o.quiet);
  DetectOptions d;
  d.min_tags = o.min_tags;
  d.stereo = !o.no_stereo;
  d.threads = o.threads;
  d.progress = [&](int done, int total) { progress.update(done, total, "stereo frames"); };
  const DetectReport r = detect_scan(scan, board, d);
  progress.finish(detail::concat(r.frames.size() / std::max(1e-9, r.seconds), " frames/s"));
  nlohmann::json j = report_json(r, scan);
  write_json(fs::path(o.out) / "detect.json", j);
  std::printf(
      "detect: %d of %zu frames posed; corner RMSE %.2f +- %.2f px (the paper: 1.21 +- 0.51 px); %.1f frames/s\n",
      r.posed(), r.frames.size(), r.rmse_mean, r.rmse_std, r.frames.size() / std::max(1e-9, r.seconds));
  int shown = 0;
  for (const auto& f : r.frames)
    if (!f.ok && shown++ < 10) std::printf("  rejected %s: %s\n", f.id.c_str(), f.rejected.c_str());
  if (shown > 10) std::printf("  ... and %d more (detect.json lists them)\n", shown - 10);
  return r;
}

DetectReport load_detect(const LabelOptions& o) {
  const fs::path p = fs::path(o.out) / "detect.json";
  return report_from_json(read_json(p, "detect"), p.string());
}

std::vector<std::string> run_select(const LabelOptions& o, const ScanInput& scan, const DetectReport& d) {
  const auto views = select_views(d, o.views);
  write_previews(scan, views, fs::path(o.out) / "previews");
  write_json(fs::path(o.out) / "select.json",
             {{"step", "select"}, {"views", views}, {"previews", "previews/NNNNNN.png"}});
  std::string list;
  for (const auto& v : views) list += " " + v;
  std::printf("select: %zu views to click:%s (previews in %s)\n", views.size(), list.c_str(),
              (fs::path(o.out) / "previews").string().c_str());
  return views;
}

// The views to click: select.json's, or a fresh selection when there is none.
std::vector<std::string> views_to_click(const LabelOptions& o, const ScanInput& scan, const DetectReport& d) {
  const fs::path p = fs::path(o.out) / "select.json";
  if (!fs::exists(p)) return run_select(o, scan, d);
  const auto j = read_json(p, "select");
  KP_REQUIRE(j.contains("views") && j["views"].is_array(), p.string(), ": no views list; run `keypose label select`");
  std::vector<std::string> views;
  for (const auto& v : j["views"]) {
    KP_REQUIRE(v.is_string(), p.string(), ": views must be frame ids (strings)");
    views.push_back(v);
  }
  return views;
}

// Step 3: the labeling page, until the labeler presses Done. Keypoints: --keypoints, else the saved
// clicks' count, else the CAD file's.
void run_serve(const LabelOptions& o, const ScanInput& scan, const DetectReport& d) {
  SessionOptions s;
  s.clicks = clicks_path(o);
  s.keypoints = o.keypoints;
  if (s.keypoints == 0 && !o.cad.empty() && !fs::exists(s.clicks))
    s.keypoints = static_cast<int>(read_cad(o.cad).keypoints.size());
  s.names = o.names;
  s.threshold_px = o.threshold;
  s.flag_px = o.flag_px;
  LabelSession session(scan, d, views_to_click(o, scan, d), s);
  ServeOptions so;
  so.host = o.host;
  so.port = o.port;
  so.on_listening = [&](const std::string& url) {
    std::printf("label serve: open %s in a browser to click %d keypoints in the views; Done there ends this step\n",
                url.c_str(), session.keypoints());
    if (o.host != "127.0.0.1" && o.host != "localhost" && o.host != "::1")
      std::printf("  (listening on %s: anyone who can reach this machine can open the page)\n", o.host.c_str());
    std::fflush(stdout);
  };
  serve(session, so);
  std::printf("label serve: done; clicks in %s\n", s.clicks.string().c_str());
  std::fflush(stdout);
}

void add_serve_options(CLI::App* c, LabelOptions& o) {
  c->add_option("--host", o.host, "Address to listen on (default: this machine only)");
  c->add_option("--port", o.port, "Port (0: any free port)")->check(CLI::Range(0, 65535));
  c->add_option("--keypoints", o.keypoints, "Keypoints to click per view (default: the saved clicks' or --cad's)")
      ->check(CLI::Range(1, 64));
  c->add_option("--names", o.names, "Keypoint names, in click order")->delimiter(',');
  c->add_option("--flag", o.flag_px, "Flag a click this far from its keypoint's reprojection (px)")
      ->check(CLI::PositiveNumber);
}

// The triangulated keypoints against a synthetic scan's truth.json (same board frame, same
// keypoint order as its clicks): truth_error.json and one line per keypoint.
void compare_with_truth(const LabelOptions& o, const TriangulateReport& r) {
  const auto truth = read_json(o.truth, "synth");
  KP_REQUIRE(truth.contains("keypoints_world") && truth["keypoints_world"].is_array(), o.truth,
             ": no keypoints_world array (is it a keypose synth truth.json?)");
  const auto& kw = truth["keypoints_world"];
  KP_REQUIRE(kw.size() == r.keypoints.size(), o.truth, ": ", kw.size(), " keypoints, the clicks have ",
             r.keypoints.size());
  nlohmann::json j{{"step", "truth"}, {"truth", o.truth}, {"keypoints_mm", nlohmann::json::array()}};
  double sum = 0, worst = 0;
  int n = 0;
  for (std::size_t i = 0; i < kw.size(); ++i) {
    const auto& k = r.keypoints[i];
    if (!k.ok) {
      j["keypoints_mm"].push_back(nullptr);
      continue;
    }
    const Eigen::Vector3d t(kw[i][0].get<double>(), kw[i][1].get<double>(), kw[i][2].get<double>());
    const double mm = 1000 * (k.world - t).norm();
    j["keypoints_mm"].push_back(mm);
    sum += mm;
    worst = std::max(worst, mm);
    ++n;
    std::printf("  keypoint %d: %.2f mm from the truth\n", k.index, mm);
  }
  j["mean_mm"] = n ? sum / n : 0.0;
  j["max_mm"] = worst;
  write_json(fs::path(o.out) / "truth_error.json", j);
  std::printf("label error against %s: mean %.2f mm, max %.2f mm over %d keypoints\n", o.truth.c_str(),
              n ? sum / n : 0.0, worst, n);
}

TriangulateReport run_triangulate(const LabelOptions& o, const ScanInput& scan, const DetectReport& d,
                                  const Clicks& clicks) {
  const TriangulateReport r = triangulate(clicks, d, scan.camera, o.threshold);
  write_json(fs::path(o.out) / "triangulate.json", report_json(r));
  for (const auto& u : r.unposed) std::printf("  clicks on frame %s not used: it has no pose\n", u.c_str());
  for (const auto& k : r.keypoints) {
    if (k.ok)
      std::printf(
          "  keypoint %d: (%.4f %.4f %.4f) m, RMSE %.2f px over %zu views, uncertainty %.2f mm (1 sigma, worst axis)\n",
          k.index, k.world.x(), k.world.y(), k.world.z(), k.rmse_px, k.views.size(), k.sigma_max_mm);
    else
      std::printf("  keypoint %d: %s\n", k.index, k.problem.c_str());
  }
  std::printf("triangulate: %s\n", r.accepted ? "accepted" : ("REJECTED: " + r.rejection).c_str());
  if (!o.truth.empty()) compare_with_truth(o, r);
  return r;
}

void run_propagate(const LabelOptions& o, const ScanInput& scan, const DetectReport& d, const TriangulateReport& t,
                   const Clicks& clicks) {
  std::optional<CadModel> cad;
  if (!o.cad.empty()) cad = read_cad(o.cad);
  Progress progress("propagate", o.quiet);
  PropagateOptions p;
  p.out = tod_path(o);
  p.cad = cad ? &*cad : nullptr;
  p.object = o.object;
  p.overwrite = o.overwrite;
  p.progress = [&](int done, int total) { progress.update(done, total, "frames"); };
  const PropagateResult r = propagate(scan, d, t, clicks, p);
  progress.finish("");
  write_json(fs::path(o.out) / "propagate.json", {{"step", "propagate"},
                                                  {"sequence", p.out.string()},
                                                  {"frames", r.frames},
                                                  {"keypoints_outside_image", r.keypoints_outside},
                                                  {"masks", cad.has_value()}});
  std::printf("propagate: %d frames labelled in %s%s\n", r.frames, p.out.string().c_str(),
              cad ? " (with masks and borders from the CAD points)" : "");
}

void add_common(CLI::App* c, LabelOptions& o, bool needs_board) {
  c->add_option("--scan", o.scan, "Scan folder: NNNNNN_L.png, NNNNNN_R.png, data_params.pbtxt")
      ->required()
      ->check(CLI::ExistingDirectory);
  c->add_option("--out", o.out, "Labeling folder: reports (detect.json, ...), previews, the labelled sequence")
      ->required();
  if (needs_board)
    c->add_option("--board", o.board, "Board YAML (default: <scan>/board.yaml)")->check(CLI::ExistingFile);
  c->add_flag("--quiet", o.quiet, "No progress output");
}

}  // namespace

void add_label_command(CLI::App& app, const GlobalOptions& global) {
  auto* label =
      app.add_subcommand("label", "Label 3D keypoints from a stereo scan on an AprilTag board and a few clicks");
  label->require_subcommand(1);
  auto o = std::make_shared<LabelOptions>();
  o->global = &global;

  auto* detect = label->add_subcommand("detect", "1. Tags and board poses in every frame (detect.json)");
  add_common(detect, *o, true);
  detect->add_flag("--no-stereo", o->no_stereo, "Pose from the left image only (no joint left+right refinement)");
  detect->add_option("--min-tags", o->min_tags, "Reject frames with fewer tags in the left image")
      ->check(CLI::Range(1, 100));
  detect->add_option("--threads", o->threads, "Threads (default: one per core)");
  detect->callback([o] { run_detect(*o, read_scan(o->scan)); });

  auto* select =
      label->add_subcommand("select", "2. Views to click, by farthest-point sampling (select.json, previews/)");
  add_common(select, *o, false);
  select->add_option("--views", o->views, "How many views")->check(CLI::Range(2, 100));
  select->callback([o] { run_select(*o, read_scan(o->scan), load_detect(*o)); });

  auto* srv = label->add_subcommand(
      "serve", "3. The labeling page: click the keypoints in the selected views in a browser (clicks.json)");
  add_common(srv, *o, false);
  add_serve_options(srv, *o);
  srv->add_option("--clicks", o->clicks, "Clicks file to load and save (default: <out>/clicks.json)");
  srv->add_option("--cad", o->cad, "CAD keypoint file (.obj): how many keypoints to click")->check(CLI::ExistingFile);
  srv->add_option("--threshold", o->threshold, "The rejection rule shown on the page: keypoint RMSE (px)")
      ->check(CLI::PositiveNumber);
  srv->callback([o] { run_serve(*o, read_scan(o->scan), load_detect(*o)); });

  auto* tri = label->add_subcommand("triangulate", "4. Keypoints in 3D from the clicks (triangulate.json)");
  add_common(tri, *o, false);
  tri->add_option("--clicks", o->clicks, "Clicks file (default: <out>/clicks.json)")->check(CLI::ExistingFile);
  tri->add_option("--threshold", o->threshold, "Reject the scan above this keypoint RMSE (px)")
      ->check(CLI::PositiveNumber);
  tri->add_option("--truth", o->truth, "A synthetic scan's truth.json: print the label error (truth_error.json)")
      ->check(CLI::ExistingFile);
  tri->callback([o] {
    const ScanInput scan = read_scan(o->scan);
    const TriangulateReport r = run_triangulate(*o, scan, load_detect(*o), load_clicks(*o, scan));
    if (!r.accepted) throw Error("the scan is rejected: " + r.rejection);
  });

  auto* prop = label->add_subcommand("propagate", "5. Labels for every posed frame, written as a TOD sequence");
  add_common(prop, *o, false);
  prop->add_option("--clicks", o->clicks, "Clicks file (default: <out>/clicks.json)")->check(CLI::ExistingFile);
  prop->add_option("--tod", o->tod, "The labelled TOD sequence folder (default: <out>/sequence)");
  prop->add_option("--object", o->object, "The object's name in the labelled sequence (default: the scan folder's)");
  prop->add_option("--cad", o->cad, "CAD keypoint file (.obj): adds masks and borders")->check(CLI::ExistingFile);
  prop->add_flag("--overwrite", o->overwrite, "Replace an existing sequence folder");
  prop->callback([o] {
    const auto tj = read_json(fs::path(o->out) / "triangulate.json", "triangulate");
    const ScanInput scan = read_scan(o->scan);
    run_propagate(*o, scan, load_detect(*o), triangulate_from_json(tj, "triangulate.json"), load_clicks(*o, scan));
  });

  auto* mc = label->add_subcommand("mc", "6. Monte Carlo study of the label error (mc.json)");
  add_common(mc, *o, true);
  mc->add_option("--views", o->views, "Clicked views per trial (farthest-point sampled)")->check(CLI::Range(2, 100));
  mc->add_option("--trials", o->trials, "Trials")->check(CLI::Range(1, 10000000));
  mc->add_option("--corner-px", o->corner_px, "RMS error of the tag corners, per pixel coordinate (px)");
  mc->add_option("--click-px", o->click_px, "RMS error of the clicks, per pixel coordinate (px)");
  mc->add_option("--seed", o->seed, "Seed");
  mc->add_option("--threads", o->threads, "Threads (default: one per core)");
  mc->callback([o] {
    const ScanInput scan = read_scan(o->scan);
    const Board board = board_for(*o);
    const DetectReport d = load_detect(*o);
    const auto tj = read_json(fs::path(o->out) / "triangulate.json", "triangulate");
    const TriangulateReport t = triangulate_from_json(tj, "triangulate.json");
    std::vector<Eigen::Vector3d> kps;
    for (const auto& k : t.keypoints)
      if (k.ok) kps.push_back(k.world);
    KP_REQUIRE(!kps.empty(), "mc: no triangulated keypoint in triangulate.json");
    std::vector<McView> views;
    for (const auto& id : select_views(d, o->views)) {
      const FramePoses* f = d.find(id);
      McView v{f->world_to_left, {}};
      for (const auto& tag : f->left_tags) v.tag_ids.push_back(tag.id);
      views.push_back(v);
    }
    Progress progress("mc", o->quiet);
    McOptions m;
    m.corner_rms_px = o->corner_px;
    m.click_rms_px = o->click_px;
    m.trials = o->trials;
    m.seed = o->seed;
    m.threads = o->threads;
    m.progress = [&](int done, int total) { progress.update(done, total, "trials"); };
    const McResult r = monte_carlo(board, scan.camera, views, kps, m);
    progress.finish("");
    write_json(fs::path(o->out) / "mc.json", report_json(r, m, static_cast<int>(views.size())));
    std::printf(
        "mc: %d trials, %zu views, corners %.2f px, clicks %.2f px RMS per axis: 3D RMSE %.2f mm (paper: 3.4 mm), "
        "mean %.2f, median %.2f, 95%% %.2f, 99%% %.2f, max %.2f mm%s\n%s",
        o->trials, views.size(), o->corner_px, o->click_px, r.rmse_mm, r.mean_mm, r.p50, r.p95, r.p99, r.max_mm,
        r.failed ? detail::concat(" (", r.failed, " trials failed)").c_str() : "", histogram(r).c_str());
  });

  auto* warp = label->add_subcommand("warp-depth",
                                     "7. A depth camera's image brought into the nearest stereo view's left image");
  add_common(warp, *o, false);
  warp->add_option("--depth", o->depth, "Depth image (16-bit PNG, mm)")->required()->check(CLI::ExistingFile);
  warp->add_option("--depth-camera", o->depth_camera, "Depth camera intrinsics (camera.json)")
      ->required()
      ->check(CLI::ExistingFile);
  warp->add_option("--depth-pose", o->depth_pose, "World-to-depth-camera transform, 16 numbers row-major")
      ->delimiter(',')
      ->expected(16);
  warp->add_option("--frame", o->depth_pose_frame,
                   "Instead of --depth-pose: the depth camera sits on the rig at camera.json's depth_in_left offset "
                   "from this frame's left camera");
  warp->add_option("--output", o->output, "Warped depth PNG (16-bit mm) to write")->required();
  warp->callback([o] {
    const ScanInput scan = read_scan(o->scan);
    const DetectReport d = load_detect(*o);
    const DepthCameraModel dc = read_depth_camera(o->depth_camera);
    Eigen::Matrix4d w2d = Eigen::Matrix4d::Identity();
    if (!o->depth_pose.empty()) {
      for (int i = 0; i < 16; ++i) w2d(i / 4, i % 4) = o->depth_pose[static_cast<std::size_t>(i)];
    } else {
      KP_REQUIRE(!o->depth_pose_frame.empty(), "warp-depth: give --depth-pose or --frame");
      const FramePoses* f = d.find(o->depth_pose_frame);
      KP_REQUIRE(f && f->ok, "warp-depth: frame ", o->depth_pose_frame, " has no pose");
      const auto cj = read_json(o->depth_camera, "synth");
      KP_REQUIRE(cj.contains("depth_in_left"), o->depth_camera, ": no depth_in_left offset for --frame");
      Eigen::Matrix4d left_to_depth = Eigen::Matrix4d::Identity();
      for (int i = 0; i < 3; ++i) left_to_depth(i, 3) = -cj["depth_in_left"][i].get<double>();
      w2d = left_to_depth * f->world_to_left;
    }
    const cv::Mat raw = read_image(o->depth, ImageMode::unchanged, "the depth image");
    double dist = 0;
    const std::string view = nearest_view(d, w2d, &dist);
    const Eigen::Matrix4d d2l = d.find(view)->world_to_left * tod::invert_transform(w2d);
    const cv::Mat warped = warp_depth(undistort_depth(raw, dc), dc.camera, d2l, scan.camera);
    tod::write_image(o->output, warped);
    write_json(fs::path(o->out) / "warp_depth.json", {{"step", "warp-depth"},
                                                      {"depth", o->depth},
                                                      {"view", view},
                                                      {"view_distance_m", dist},
                                                      {"output", o->output}});
    std::printf("warp-depth: into frame %s (two-point distance %.3f m), %d of %d pixels with depth, written to %s\n",
                view.c_str(), dist, cv::countNonZero(warped), warped.cols * warped.rows, o->output.c_str());
  });

  auto* run = label->add_subcommand("run", "detect, select, [serve,] triangulate and propagate in one go");
  add_common(run, *o, true);
  run->add_option("--clicks", o->clicks, "Clicks file (default: <out>/clicks.json, from --serve)");
  run->add_flag("--serve", o->serve, "After select, serve the labeling page and go on when the labeler presses Done");
  add_serve_options(run, *o);
  run->add_option("--tod", o->tod, "The labelled TOD sequence folder (default: <out>/sequence)");
  run->add_option("--object", o->object, "The object's name in the labelled sequence (default: the scan folder's)");
  run->add_option("--cad", o->cad, "CAD keypoint file (.obj): adds masks and borders")->check(CLI::ExistingFile);
  run->add_option("--truth", o->truth, "A synthetic scan's truth.json: print the label error (truth_error.json)")
      ->check(CLI::ExistingFile);
  run->add_option("--views", o->views, "Views to select for clicking")->check(CLI::Range(2, 100));
  run->add_option("--threshold", o->threshold, "Reject the scan above this keypoint RMSE (px)")
      ->check(CLI::PositiveNumber);
  run->add_flag("--overwrite", o->overwrite, "Replace an existing sequence folder");
  run->add_option("--threads", o->threads, "Threads (default: one per core)");
  run->callback([o] {
    const ScanInput scan = read_scan(o->scan);
    KP_REQUIRE(o->serve || fs::exists(clicks_path(*o)), "label run: ", clicks_path(*o).string(),
               " does not exist; give --clicks FILE, or --serve to click them in the browser");
    // Before the long steps: clicks of another scan, or a page without a keypoint count, fail now.
    if (fs::exists(clicks_path(*o))) load_clicks(*o, scan);
    KP_REQUIRE(!o->serve || o->keypoints > 0 || !o->cad.empty() || fs::exists(clicks_path(*o)),
               "label run --serve: how many keypoints to click? Give --keypoints N or --cad FILE");
    const DetectReport d = run_detect(*o, scan);
    run_select(*o, scan, d);
    if (o->serve) run_serve(*o, scan, d);
    const Clicks clicks = load_clicks(*o, scan);
    const TriangulateReport t = run_triangulate(*o, scan, d, clicks);
    if (!t.accepted) throw Error("the scan is rejected: " + t.rejection + " (reports kept in " + o->out + ")");
    run_propagate(*o, scan, d, t, clicks);
  });

  add_label_export_bop_command(*label);
}

}  // namespace kp::app
