// keypose synth: renders a synthetic stereo scan of a glass object on an AprilTag board as a TOD
// sequence folder with the truth for the labeling tools (see synth/scan.h); keypose bench synth
// times the rendering.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/board_file.h"
#include "apps/commands.h"
#include "apps/progress.h"
#include "core/error.h"
#include "synth/corpus.h"
#include "synth/scan.h"
#include "synth/texture.h"
#include "synth/trajectory.h"

namespace kp::app {

namespace {

struct SynthOptions {
  synth::ScanOptions scan;
  std::string board;
  int width = 0, height = 0;
  double fx = 0, baseline = 0;
  bool no_depth = false, quiet = false, json = false;
  const GlobalOptions* global = nullptr;  // the tool's options (--lenient for --board)
};

void add_scan_options(CLI::App* cmd, SynthOptions& o) {
  auto& s = o.scan;
  cmd->add_option("--object", s.object, "ball, bottle, cup, mug or loving_cup (two handles: the symmetric object)");
  cmd->add_option("--radius", s.params.radius, "Object radius, m (default per object)");
  cmd->add_option("--height", s.params.height, "Object height, m (default per object)");
  cmd->add_option("--wall", s.params.wall, "Glass wall thickness, m (default per object)");
  cmd->add_option("--texture", s.texture,
                  "Board texture: pebbles, wood, fabric, noise, checker, stripes, blobs, or an image file");
  cmd->add_option("--frames", s.trajectory.frames, "Frames in the scan")->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", s.seed, "Seed: the same seed gives the same scan");
  cmd->add_option("--board", o.board, "Board YAML (default: 8 tag36h11 tags along the borders)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--width", o.width, "Image width (default 1280, the TOD camera)");
  cmd->add_option("--image-height", o.height, "Image height (default 720)");
  cmd->add_option("--fx", o.fx, "Focal length in px (default 675.6; the principal point stays centred)");
  cmd->add_option("--baseline", o.baseline, "Stereo baseline in m (default 0.120)");
  cmd->add_option("--min-distance", s.trajectory.min_distance, "Closest camera distance to the board centre, m");
  cmd->add_option("--max-distance", s.trajectory.max_distance, "Farthest camera distance, m");
  cmd->add_option("--min-elevation", s.trajectory.min_elevation, "Lowest camera elevation, degrees");
  cmd->add_option("--max-elevation", s.trajectory.max_elevation, "Highest camera elevation, degrees");
  cmd->add_option("--noise", s.noise, "Sensor noise sd (0-255 scale)");
  cmd->add_option("--motion-blur", s.motion_blur, "Sub-frames averaged along the path (0: none)");
  cmd->add_option("--threads", s.threads, "Render threads (default: one per core)");
}

// --width / --image-height / --fx / --baseline on the TOD camera.
void apply_camera_options(tod::CameraModel& c, int width, int height, double fx, double baseline) {
  if (width > 0 || height > 0) {
    // Another resolution keeps the horizontal field of view (width given) and a central principal point.
    const double scale = width > 0 ? static_cast<double>(width) / c.resx : static_cast<double>(height) / c.resy;
    c.fx *= scale;
    c.fy *= scale;
    c.resx = width > 0 ? width : static_cast<int>(std::lround(c.resx * scale));
    c.resy = height > 0 ? height : static_cast<int>(std::lround(c.resy * scale));
    c.cx = (c.resx - 1) / 2.0;
    c.cy = (c.resy - 1) / 2.0;
  }
  if (fx > 0) c.fx = c.fy = fx;
  if (baseline > 0) c.baseline = baseline;
}

void apply_camera(SynthOptions& o) {
  apply_camera_options(o.scan.camera, o.width, o.height, o.fx, o.baseline);
  if (!o.board.empty()) o.scan.board = read_board_file(o.board, *o.global);
}

void add_corpus_command(CLI::App* synth) {
  struct Options {
    synth::CorpusOptions corpus;
    std::string objects = "bottle,cup,mug,ball";
    int width = 0, height = 0;
    bool quiet = false, json = false;
  };
  auto o = std::make_shared<Options>();
  auto& c = o->corpus;
  auto* cmd = synth->add_subcommand(
      "corpus", "Render a training corpus: many instances, textures, poses and scenes, with a split file");
  cmd->add_option("--out", c.out, "Corpus folder (<object>_<i>/texture_<j>_pose_<k>/, objects/, textures/, split.json)")
      ->required();
  cmd->add_option("--objects", o->objects, "Comma-separated object kinds (ball, bottle, cup, mug, loving_cup)");
  cmd->add_option("--instances", c.instances, "Instances per object, each with its own shape and glass")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--textures", c.textures, "Procedural board textures (families with parameters drawn per texture)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--texture-images", c.texture_images, "More board textures from image files")
      ->check(CLI::ExistingFile);
  cmd->add_option("--poses", c.poses, "Object placements per texture (the dataset has 2)")->check(CLI::Range(1, 20));
  cmd->add_option("--frames", c.frames, "Stereo frames per scan")->check(CLI::Range(2, 10000));
  cmd->add_option("--test-textures", c.test_textures, "Textures held out for testing (instance level)");
  cmd->add_option("--val-textures", c.val_textures, "Textures held out for choosing the checkpoint");
  cmd->add_option("--heldout-instances", c.heldout_instances,
                  "Instances per object held out for testing (category level)");
  cmd->add_option("--glass-haze", c.max_haze,
                  "Most haze on an instance's glass: the share of the room's light each glass surface scatters "
                  "(drawn per instance from 0 to this; default 0, clean glass; BENCHMARKS.md measures 0.1)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--faded-mats", c.faded_mats,
                  "Share of the procedural mats drawn faded or dark: their pattern at 10-60 % of its contrast over "
                  "a flat colour from near black to pale (default 0: every mat at full contrast, as corpora "
                  "made before this option)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--max-distractors", c.max_distractors, "Most opaque clutter objects per scan")
      ->check(CLI::Range(0, 8));
  cmd->add_option("--camera-paths", c.camera_paths,
                  "capture: low around the table as the public dataset was captured; top-down: looking down at "
                  "the whole board (default)")
      ->check(CLI::IsMember(synth::camera_path_names()));
  cmd->add_option("--scene", c.scene,
                  "booth: the board on a table against close walls with lamps glowing on them, and a real "
                  "camera's white balance, vignetting and noise, as the public dataset was captured (default); "
                  "room: an endless table in a wide room, an ideal camera (corpora made before this option)")
      ->check(CLI::IsMember(synth::scene_names()));
  cmd->add_option("--object-free-frames", c.object_free_frames,
                  "Frames of each test scan rendered again without the object (<scan>/object_free/), where a "
                  "finder must find nothing (keypose eval --find); a finished corpus gains them (default 0)")
      ->check(CLI::Range(0, 10000));
  cmd->add_option("--hard-negative-frames", c.hard_negative_frames,
                  "Frames of each training scan rendered again without the object: a finder (loss_find, "
                  "negative_crops) trains on them at the object's own place; a finished corpus gains them "
                  "(default 0)")
      ->check(CLI::Range(0, 10000));
  cmd->add_flag("--registered-depth", c.registered_depth,
                "Depth registered with every left image, as the public dataset has it: NNNNNN_Do.exr (the opaque "
                "twin's) and NNNNNN_Dt.exr (a depth sensor's on the glass), float metres; for RGB-D methods "
                "(configs/densefusion_*.yaml); a finished corpus gains them");
  cmd->add_option("--seed", c.seed, "Seed: the same seed and options give the same corpus");
  cmd->add_option("--width", o->width, "Image width (default 1280, the TOD camera; 640 renders 4x faster)");
  cmd->add_option("--image-height", o->height, "Image height (default: the TOD aspect)");
  cmd->add_option("--threads", c.threads, "Render threads (default: one per core)");
  cmd->add_flag("--overwrite", c.overwrite, "Start again: remove what the folder holds");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->add_flag("--json", o->json, "Print a JSON summary");
  cmd->callback([o] {
    auto& c = o->corpus;
    c.objects.clear();
    for (std::size_t a = 0; a <= o->objects.size();) {
      const std::size_t b = std::min(o->objects.find(',', a), o->objects.size());
      if (b > a) c.objects.push_back(o->objects.substr(a, b - a));
      a = b + 1;
    }
    apply_camera_options(c.camera, o->width, o->height, 0, 0);
    Progress progress("corpus", o->quiet);
    c.progress = [&](int done, int total, const std::string& scan) { progress.update(done, total, scan); };
    const synth::CorpusResult r = synth::make_corpus(c);
    progress.finish(detail::concat(r.scans, " scans (", r.rendered, " rendered, ", r.reused, " already there), ",
                                   r.frames, " frames in ", r.seconds, " s"));
    if (o->json) {
      std::printf("%s\n", nlohmann::json{{"out", c.out.string()},
                                         {"scans", r.scans},
                                         {"rendered", r.rendered},
                                         {"reused", r.reused},
                                         {"frames", r.frames},
                                         {"object_free_frames", r.object_free},
                                         {"registered_depth_frames", r.depth_frames},
                                         {"seconds", r.seconds},
                                         {"split", r.split.string()}}
                              .dump(2)
                              .c_str());
    } else {
      std::printf("%s: %d scans, %d frames (%d rendered now, %d from an earlier run); split: %s\n",
                  c.out.string().c_str(), r.scans, r.frames, r.rendered, r.reused, r.split.string().c_str());
    }
  });
}

}  // namespace

void add_synth_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<SynthOptions>();
  o->global = &global;
  auto* cmd =
      app.add_subcommand("synth", "Render a synthetic stereo scan of a glass object on an AprilTag board (TOD folder)");
  cmd->add_option("--out", o->scan.out, "Output folder (a TOD sequence folder)");
  add_corpus_command(cmd);
  add_scan_options(cmd, *o);
  cmd->add_option("--clicks", o->scan.click_views, "Views with simulated keypoint clicks (clicks.json)");
  cmd->add_option("--click-noise", o->scan.click_noise, "Pixel noise of the simulated clicks (sd)");
  cmd->add_flag("--opaque", o->scan.opaque_twin, "Also render the opaque twin (opaque/)");
  cmd->add_option("--object-free-frames", o->scan.object_free_frames,
                  "Frames rendered again without the object (object_free/: the same board, room and clutter)")
      ->check(CLI::Range(0, 100000));
  cmd->add_flag("--no-depth", o->no_depth, "Skip the RGB-D camera's depth images");
  cmd->add_flag("--registered-depth", o->scan.registered_depth,
                "Also the depth registered with each left image, as the public dataset has it: NNNNNN_Do.exr "
                "(the opaque twin's) and NNNNNN_Dt.exr (a depth sensor's on the glass), float metres");
  cmd->add_flag("--overwrite", o->scan.overwrite, "Replace an existing output folder");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->add_flag("--json", o->json, "Print a JSON summary");
  cmd->callback([o, cmd] {
    if (cmd->got_subcommand("corpus")) return;
    KP_REQUIRE(!o->scan.out.empty(), "synth: --out is required (or use `keypose synth corpus`)");
    apply_camera(*o);
    o->scan.depth = !o->no_depth;
    Progress progress("synth", o->quiet);
    o->scan.progress = [&](int done, int total) { progress.update(done, total, "stereo frames"); };
    const synth::ScanResult r = synth::make_scan(o->scan);
    int usable = 0;
    for (int t : r.tags_seen) usable += t >= 3;
    progress.finish(detail::concat(r.frames, " frames, ", r.frames / r.seconds, " frames/s"));
    if (o->json) {
      std::printf("%s\n", nlohmann::json{{"out", o->scan.out.string()},
                                         {"frames", r.frames},
                                         {"frames_with_3_tags", usable},
                                         {"seconds", r.seconds},
                                         {"tags_seen", r.tags_seen}}
                              .dump(2)
                              .c_str());
    } else {
      std::printf("%s: %d frames of a glass %s on %s (%d see 3 or more tags), %.1f s\n", o->scan.out.string().c_str(),
                  r.frames, o->scan.object.c_str(), o->scan.texture.c_str(), usable, r.seconds);
    }
  });
}

void add_bench_synth_command(CLI::App& bench, const GlobalOptions& global) {
  auto o = std::make_shared<SynthOptions>();
  o->global = &global;
  auto* cmd = bench.add_subcommand("synth", "Synthetic stereo frames per second (rendering only)");
  add_scan_options(cmd, *o);
  auto n = std::make_shared<int>(8);
  cmd->add_option("--count", *n, "Frames to render")->check(CLI::Range(1, 1000));
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, n] {
    apply_camera(*o);
    const double s = synth::time_stereo_frame(o->scan, *n);
    if (o->json) {
      std::printf("%s\n", nlohmann::json{{"seconds_per_stereo_frame", s},
                                         {"frames_per_s", 1 / s},
                                         {"frames", *n},
                                         {"resolution", {o->scan.camera.resx, o->scan.camera.resy}}}
                              .dump(2)
                              .c_str());
    } else {
      std::printf("%dx%d stereo frames of a glass %s: %.3f s each, %.2f frames/s (%d frames, all cores)\n",
                  o->scan.camera.resx, o->scan.camera.resy, o->scan.object.c_str(), s, 1 / s, *n);
    }
  });
}

}  // namespace kp::app
