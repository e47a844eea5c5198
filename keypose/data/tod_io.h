// Reading and writing the Transparent Object Dataset (TOD) as the public release lays it out:
//   <object>/texture_<T>_pose_<P>/NNNNNN_{L,R}.png, NNNNNN_{L,R}.pbtxt, NNNNNN_{mask,border}.png,
//   data_params.pbtxt
// Labels are text protobufs (keypose/proto/tod.proto) parsed by protobuf's TextFormat. Every
// problem is reported with the file it is in.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "keypose/data/geometry.h"

namespace kp::tod {

namespace fs = std::filesystem;

struct Keypoint {
  double u = 0, v = 0;  // pixels
  double z = 0;         // camera-frame depth, metres
  bool visible = true;
};

// One camera's view of the keypoints: where it is (world-to-camera), its intrinsics, and the
// keypoints' image positions and depths in it.
struct View {
  Eigen::Matrix4d world_to_camera = Eigen::Matrix4d::Identity();
  CameraModel camera;
  std::vector<Keypoint> keypoints;

  // Keypoint i in this camera's frame (from u, v, z) and in the world.
  Eigen::Vector3d camera_point(std::size_t i) const;
  Eigen::Vector3d world_point(std::size_t i) const;
  // The keypoints' mean image position, where eval and predict centre the crop ((0, 0) for none).
  Eigen::Vector2d centroid() const;
};

// The contents of one NNNNNN_{L,R}.pbtxt.
struct FrameLabels {
  View kp_target;                  // this camera
  std::vector<View> proj_targets;  // other frames' cameras (for the projection loss)
  bool mirrored = false;
};

struct DataParams {
  int resx = 0, resy = 0, num_kp = 0;
  CameraModel camera;
};

FrameLabels read_labels(const fs::path& pbtxt);
DataParams read_data_params(const fs::path& pbtxt);
// Writers replace the file atomically (a temporary renamed into place).
void write_labels(const fs::path& pbtxt, const FrameLabels& labels);
void write_data_params(const fs::path& pbtxt, const DataParams& params);

struct Frame {
  std::string id;                                                                       // "000001"
  fs::path left_image, right_image, left_labels_file, right_labels_file, mask, border;  // mask, border may be empty
  FrameLabels left, right;
  bool labelled = true;  // false: a raw pair (read with Labels::optional), `left` and `right` empty
};

struct Sequence {
  fs::path dir;
  std::string object;  // the parent folder's name ("bottle_0")
  std::string name;    // the folder's name ("texture_5_pose_0")
  DataParams params;
  std::vector<Frame> frames;
};

// A sequence's object is the name of its parent folder (<object>/texture_<T>_pose_<P>), unless
// the folder holds sequence.json {"object": NAME}, as keypose label propagate writes it (its
// sequences live in <labels>/sequence, whose parent is no object's name).
void write_sequence_object(const fs::path& dir, const std::string& object);
// A scan folder's name as an object name ("scans/mug_wood/" -> "mug_wood").
std::string scan_object_name(const fs::path& scan_dir);

// Whether frames must carry their NNNNNN_{L,R}.pbtxt labels (training, evaluation) or may be raw
// stereo pairs (prediction on a user's own capture).
enum class Labels { required, optional };

// One sequence folder; throws kp::Error naming the file at fault.
Sequence read_sequence(const fs::path& dir, Labels labels = Labels::required);

struct Dataset {
  std::vector<Sequence> sequences;
  std::vector<std::string> problems;  // sequences that failed to load, one message each
  std::size_t frame_count() const;
};

// Sequences under each root: a sequence folder, an object folder or a whole tree. Bad sequences
// are skipped and listed in problems; a root with no sequence at all throws.
Dataset read_dataset(const std::vector<fs::path>& roots, Labels labels = Labels::required);

struct StereoImages {
  cv::Mat left, right;  // 8-bit, 3 channels, BGR (OpenCV's order)
};
// The frame's images, checked against each other and against data_params.
StereoImages load_images(const Sequence& seq, const Frame& frame);

// A frame's object-free twin: the same view rendered again with the object taken away
// (<sequence>/object_free/<id>_{L,R}.png, keypose synth --object-free-frames), which the finder
// trains and is evaluated on. None when the sequence holds no twin of this frame.
inline constexpr const char* kObjectFreeFolder = "object_free";
std::optional<StereoImages> load_object_free_images(const Sequence& seq, const Frame& frame);

// Writes an image (format from the extension) via a temporary file renamed into place, so a
// failed or interrupted write leaves no partial file.
void write_image(const fs::path& path, const cv::Mat& image);

}  // namespace kp::tod
