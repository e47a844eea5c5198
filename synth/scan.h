// A whole synthetic scan: a robot-like stereo trajectory around a glass object on an AprilTag
// board, written as a TOD sequence folder that the TOD reader loads, plus the truth the labeling
// pipeline is tested against:
//   NNNNNN_{L,R}.png, NNNNNN_{L,R}.pbtxt (kp_target + 6 farthest-point proj_targets),
//   NNNNNN_mask.png, NNNNNN_border.png, data_params.pbtxt      the TOD sequence
//   board.yaml          the board the tags were printed from (what `keypose label` reads)
//   clicks.json         simulated 2D clicks on farthest-point views, with pixel noise
//   truth.json          camera poses, object pose, keypoints in the world, tags seen per frame
//   object.obj          the object's CAD keypoint file (surface points + keypoint cubes)
//   NNNNNN_Do.exr, NNNNNN_Dt.exr   (with registered_depth) depth registered with the left image,
//                       as the public dataset has it (keypose/data/depth_io.h): the opaque twin's
//                       and the transparent object's as `sensor` reads them (synth/depth_sensor.h);
//                       rendered after the scan, so a finished scan can gain them (add_registered_depth)
//   depth/              RGB-D camera: camera.json, NNNNNN_true.png (the opaque twin) and
//                       NNNNNN_tof.png (time-of-flight-like on the glass), 16-bit millimetres
//   opaque/             (with opaque_twin) the same views with the object opaque
//   object_free/        (with object_free_frames) some views again with the object taken away:
//                       NNNNNN_{L,R}.png of the same board, room, clutter and noise, for a finder's
//                       false finds (a pair where nothing is to be found)
// The folder is built under <out>.partial and renamed when complete.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "keypose/data/geometry.h"
#include "keypose/data/tod_io.h"
#include "synth/depth_sensor.h"
#include "synth/scene.h"
#include "synth/shapes.h"
#include "synth/trajectory.h"
#include "tags/board.h"

namespace kp::synth {

// The camera of the public sample's data_params.pbtxt (a ZED-like 1280x720 pair, 0.12 m baseline).
tod::CameraModel tod_camera();

struct DepthCamera {
  tod::CameraModel camera{525, 525, 319.5, 239.5, 0, 640, 480};
  // Pose in the left camera's frame: a camera 5 cm above and 3 cm right of the left lens.
  Eigen::Vector3d offset{0.03, -0.05, 0.0};
};

// How the capture looks, beyond the board and object: light, exposure, the glass, the room and
// clutter. The defaults are the scene `keypose synth` has always rendered.
struct SceneLook {
  Eigen::Vector3d light{0.35, -0.45, 0.82};  // direction towards the light
  double ambient = 0.62, light_strength = 0.38;
  double exposure = 1.0;
  double ior = 1.5;
  Eigen::Vector3d absorption{1.5, 0.6, 1.2};  // per metre, B G R: the glass tint
  double haze = 0;                            // the glass's scatter of the room's light (scene.h)
  Eigen::Vector3d wall_tint{1, 1, 1};
  MatTone mat;                                      // the board texture's tone (texture.h): faded or dark
  std::string table_texture = "noise";              // the table around the board (texture.h names)
  double table_contrast = 0.08, table_level = 196;  // the table texture blended towards a grey level
  double lens_blur = 0.6;                           // px sigma
  int distractors = 0;                              // opaque clutter objects on the board, away from the object
  Room room;  // walls, the table's edge, the floor and lamps (scene.h); walls are kept behind the camera's path
  // The camera, on the rendered pair before its sensor noise:
  Eigen::Vector3d white_balance{1, 1, 1};  // per-channel gain, B G R
  double vignette = 0;                     // brightness lost in the image corners, 0..1 (cos^4-like falloff)
  double dark_noise = 0;                   // extra noise sd at black, fading to none at white (shot noise)
};

struct ScanOptions {
  std::filesystem::path out;
  std::string object = "bottle";
  ObjectParams params;
  std::string texture = "wood";
  std::uint64_t seed = 1;
  std::uint64_t texture_seed = 0;  // the board texture's seed; 0: `seed` (a corpus shares one texture over scans)
  tod::CameraModel camera = tod_camera();
  Board board = default_board();
  TrajectoryOptions trajectory;
  SceneLook look;
  double noise = 2.0;        // sensor noise sd, 0..255
  int motion_blur = 0;       // sub-frames averaged along the path (0: none)
  bool require_tags = true;  // refuse a path that never sees 3 tags at once (labeling needs them; training does not)
  int click_views = 6;
  double click_noise = 2.0;  // px sd of the simulated clicks
  bool depth = true;
  DepthCamera depth_camera;
  bool registered_depth = false;  // NNNNNN_Do.exr / NNNNNN_Dt.exr beside the left image
  DepthSensor sensor;             // how both are read (the RGB-D camera's depth/ keeps its own model)
  bool opaque_twin = false;
  // Frames (spread evenly over the path) rendered again without the object into object_free/;
  // written after the scan, so a finished scan can gain them (add_object_free_frames).
  int object_free_frames = 0;
  bool overwrite = false;
  int threads = 0;  // 0: one per core
  std::function<void(int done, int total)> progress;
};

struct ScanResult {
  int frames = 0;
  std::vector<int> tags_seen;  // fully visible tags per frame
  double seconds = 0;
};

ScanResult make_scan(const ScanOptions& options);

// Renders options.object_free_frames of the finished scan in options.out again without the
// object, into object_free/ (built under object_free.partial and renamed when complete). Nothing
// to do when the folder exists. Returns the frames rendered.
int add_object_free_frames(const ScanOptions& options);
using tod::kObjectFreeFolder;

// Renders the registered depth images (options.registered_depth) of every frame of the finished
// scan in options.out that lacks them. Returns the frames rendered.
int add_registered_depth(const ScanOptions& options);

// Rendering only (no files): seconds per stereo frame, for `keypose bench synth`.
double time_stereo_frame(const ScanOptions& options, int frames);

}  // namespace kp::synth
