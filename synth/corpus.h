// A synthetic training corpus in the public dataset's layout, for models that must work on scenes
// they have never seen:
//   <out>/<object>_<i>/texture_<j>_pose_<k>/   one scan (scan.h) per instance, texture and pose
//   <out>/objects/<object>_<i>.obj             the instance's CAD keypoint file
//   <out>/textures/texture_<j>.png             the board texture j as printed (shared by every
//                                              scan of texture j, as a real backdrop is)
//   <out>/split.json                           the paper's protocol (split.h)
//   <out>/corpus.json                          the options it was made with
// Instances vary the object's shape (radius, height, wall) and glass (index, tint); textures are
// procedural families with parameters drawn per texture, or image files; every scan draws its own
// light, exposure, noise, blur, table, room and clutter. A scan folder appears only when complete,
// so a killed run continues where it stopped.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "synth/scan.h"

namespace kp::synth {

// The scenes a corpus draws (`--scene`):
//   booth  as the public dataset was captured: the board on a table against walls close behind
//          and beside it (the table's edge and the floor below in view), 0-2 lamps glowing on the
//          walls (their reflections on the glass and the board), and the camera's own look: white
//          balance, vignetting, noise that grows in the dark;
//   room   the board on an endless table in a wide room, no lamps in view, an ideal camera: the
//          scene of every corpus made before the option (their corpus.json does not name it).
// The booth is the default: it trains better for the synthetic held-out sets and the real frames
// alike (BENCHMARKS.md, "Synthetic to real").
inline constexpr const char* kDefaultScene = "booth";
inline constexpr const char* kEarlierScene = "room";
const std::vector<std::string>& scene_names();

struct CorpusOptions {
  std::filesystem::path out;
  std::vector<std::string> objects{"bottle", "cup", "mug", "ball"};
  int instances = 3;                        // per object
  int textures = 10;                        // procedural board textures
  std::vector<std::string> texture_images;  // more textures from image files (after the procedural ones)
  int poses = 2;                            // object placements per texture, as in the dataset
  int frames = 20;                          // stereo frames per scan
  int test_textures = 2;                    // held out for testing (instance level)
  int val_textures = 1;                     // held out for model selection
  int heldout_instances = 1;                // per object, held out for testing (category level)
  int max_distractors = 2;
  double max_haze = 0;  // each instance's glass scatters U(0, max_haze) of the room's light (scene.h); 0: clean
  // The share of procedural board textures drawn faded or dark (texture.h MatTone): the pattern at
  // 10-60 % of its contrast over a flat colour. 0: every mat at full contrast, as corpora were before.
  double faded_mats = 0;
  std::string camera_paths = kDefaultCameraPaths;  // trajectory.h: capture or top-down
  std::string scene = kDefaultScene;               // booth or room (above)
  // Frames of each test scan (test_texture, test_instance) rendered again without the object
  // (scan.h object_free/), where a finder must find nothing. Not one of the corpus's options
  // (corpus.json): a finished corpus gains them when asked.
  int object_free_frames = 0;
  // The same for the training scans: their object-free twins are the finder's hard negatives
  // (training crops them at the object's own place). Not one of the corpus's options either.
  int hard_negative_frames = 0;
  // Every scan's depth registered with its left image (scan.h), for RGB-D methods; not one of the
  // corpus's options either (a finished corpus gains them when asked).
  bool registered_depth = false;
  std::uint64_t seed = 1;
  tod::CameraModel camera = tod_camera();
  bool overwrite = false;
  int threads = 0;
  std::function<void(int done, int total, const std::string& scan)> progress;  // stereo frames
};

struct CorpusResult {
  int scans = 0, rendered = 0, reused = 0, frames = 0;
  int object_free = 0;   // object-free frames rendered by this run
  int depth_frames = 0;  // frames whose registered depth this run rendered
  double seconds = 0;
  std::filesystem::path split;
};

CorpusResult make_corpus(const CorpusOptions& options);

// The shape of instance `index` of `object` in a corpus made with `seed` (instance 0 too is drawn).
ObjectParams instance_params(const std::string& object, int index, std::uint64_t seed);

}  // namespace kp::synth
