// Step 5, propagate: the triangulated keypoints projected into every posed frame (left and
// right: u, v, depth, visible = inside the image), written as a TOD sequence folder: the images,
// NNNNNN_{L,R}.pbtxt with the frame's kp_target and the clicked views as proj_targets,
// data_params.pbtxt; with a CAD keypoint file also NNNNNN_mask.png and _border.png, from the CAD
// surface points placed by the keypoints' pose. Built under <out>.partial and renamed when whole.
#pragma once

#include <filesystem>
#include <optional>

#include "keypose/data/cad.h"
#include "keypose/data/tod_io.h"
#include "labeling/clicks.h"
#include "labeling/triangulate.h"

namespace kp::label {

struct PropagateOptions {
  std::filesystem::path out;
  const CadModel* cad = nullptr;
  // The object's name, written into the sequence (sequence.json) so that readers name it so
  // rather than after the folder the labels were written to; empty: the scan folder's name.
  std::string object;
  bool overwrite = false;
  std::function<void(int done, int total)> progress;
};

struct PropagateResult {
  int frames = 0;
  int keypoints_outside = 0;  // projections outside their image (marked not visible)
};

PropagateResult propagate(const ScanInput& scan, const DetectReport& poses, const TriangulateReport& points,
                          const Clicks& clicks, const PropagateOptions& options);

// The keypoints seen from a camera (TOD view).
tod::View project_view(const tod::CameraModel& camera, const Eigen::Matrix4d& world_to_camera,
                       const std::vector<Eigen::Vector3d>& world_points);

}  // namespace kp::label
