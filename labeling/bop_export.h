// A labelled sequence (TOD folder, `keypose label propagate`) as a scene of a BOP dataset (the
// Benchmark for 6D Object Pose Estimation, bop.felk.cvut.cz; its format documentation is
// docs/bop_datasets_format.md of the bop_toolkit), so that the BOP toolkit's loaders and
// evaluation read the labels:
//
//   OUT/camera.json                       the sequence camera (fx, fy, cx, cy, width, height, depth_scale)
//   OUT/models/obj_NNNNNN.ply             the CAD file's surface points in mm (vertices only: the
//                                         public CAD files are point samples, not meshes)
//   OUT/models/models_info.json           per object: diameter, bounding box, and for objects with two
//                                         keypoints (bottles, cups) the continuous symmetry about their
//                                         axis, which the keypoints cannot resolve
//   OUT/<split>/<scene>/scene_camera.json per image: cam_K, depth_scale, cam_R_w2c, cam_t_w2c (mm)
//   OUT/<split>/<scene>/scene_gt.json     per image: the object's cam_R_m2c, cam_t_m2c (mm), obj_id;
//                                         the pose fitted to the labelled keypoints from the CAD ones
//   OUT/<split>/<scene>/rgb/NNNNNN.png    the left images
//   OUT/<split>/<scene>/depth/NNNNNN.png  16-bit depth (mm) where a warped depth image exists
//
// Image ids are the frame numbers. The scene is written beside its place and renamed into it, so
// an interrupted export leaves no half scene.
#pragma once

#include <filesystem>
#include <string>

namespace kp::label {

struct BopExportOptions {
  std::filesystem::path sequence, cad, out;
  std::filesystem::path depth_dir;  // <frame id>.png files of `label warp-depth` (optional)
  std::string split = "test";
  int scene_id = 1, obj_id = 1;
  bool overwrite = false;  // replace an existing scene of that id
};

struct BopExportReport {
  std::filesystem::path scene_dir;
  int images = 0, depth_images = 0;
  double worst_fit_rms_mm = 0;  // the largest keypoint residual of a frame's pose fit
};

BopExportReport export_bop(const BopExportOptions& options);

}  // namespace kp::label
