// The library's entry point for programs that embed KeyPose (a grasping node, a ROS driver): a
// trained model on a Vulkan device, asked for the keypoints of objects in rectified stereo pairs.
//
//   kp::Predictor predictor("runs/bottle", {.cad = "bottle_0.obj"});
//   kp::PredictRequest req{left, right, kp::tod::read_data_params("data_params.pbtxt").camera, {u, v}};
//   kp::Prediction p = predictor.predict(req);   // p.keypoints[k].xyz, p.pose->object_to_camera
//   kp::PairFinding f = predictor.find(req);      // no centre: found first; f.predictions empty if not
//
// Images are cv::Mat (8-bit BGR, as cv::imread gives); raw buffers need no copy:
// cv::Mat(height, width, CV_8UC3, pointer, row_bytes) wraps them. A detector's box gives the
// centre through kp::box_center(x, y, w, h).
//
// Build against the installed package: find_package(KeyPose REQUIRED) and
// target_link_libraries(app KeyPose::predict) (examples/predict_pair).
//
// Threads: one Predictor may be shared; its calls are serialised on its device (a Vulkan queue
// runs one command stream), so concurrent callers wait for each other. For throughput give many
// crops to one call (one forward pass), or make one Predictor per device.
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "keypose/checkpoint.h"
#include "keypose/data/tod_io.h"
#include "keypose/find.h"
#include "keypose/predict.h"

namespace kp {

struct PredictorOptions {
  // Vulkan device: an index or a name substring as `keypose devices` lists them; empty:
  // $KEYPOSE_DEVICE, else the first discrete GPU, else device 0.
  std::string device;
  // CAD keypoint file (.obj, the dataset's <object>.obj): each prediction then carries the 6D
  // pose. Its keypoint count must be the model's.
  std::filesystem::path cad;
  // Test-time mirroring (predict_batch_checked): each crop is also predicted on the mirror
  // image and the two averaged; twice the forward passes for better keypoints.
  bool mirror_average = false;
  // The familiarity check (keypose/familiarity.h): each prediction says how like the training
  // crops its crop is (Prediction::familiarity), from the model folder's familiarity.json (a
  // model trained before the check has none: no score). It needs the mirror image's pass too:
  // twice the forward passes, shared with mirror_average.
  bool check_familiarity = true;
};

// One pair's result in a batch of predict_or_find: predicted at its centre, or searched first.
struct PairOutcome {
  std::optional<Prediction> at_centre;  // a pair with a centre: its keypoints
  std::optional<PairFinding> finding;   // a searched pair: the search and the objects found
  // The keypoints: at the centre, of the first object found, or none (nothing found).
  const Prediction* prediction() const {
    if (at_centre) return &*at_centre;
    return finding && !finding->predictions.empty() ? &finding->predictions.front() : nullptr;
  }
  Prediction* prediction() { return const_cast<Prediction*>(std::as_const(*this).prediction()); }  // to move from
};

class Predictor {
 public:
  // Loads a checkpoint folder of `keypose train` (model.json, model.safetensors). Throws
  // kp::Error naming the file and the problem (no checkpoint there, another config, a corrupt
  // file, a CAD file with another number of keypoints, no such device).
  explicit Predictor(const std::filesystem::path& model_dir, const PredictorOptions& options = {});
  ~Predictor();
  Predictor(const Predictor&) = delete;
  Predictor& operator=(const Predictor&) = delete;

  // The keypoints of the object around request.center; throws kp::Error on images that do not
  // match their camera or a crop that leaves the image.
  Prediction predict(const PredictRequest& request);
  // Several crops in one forward pass (the same results as one call each); `tensors` receives
  // what the network saw and gave.
  std::vector<Prediction> predict(std::span<const PredictRequest> requests, NetworkTensors* tensors = nullptr);

  // Without a centre or a box: the object found in the pair first (keypose/find.h: one pass of
  // the network over the whole pair), then predicted as at a given centre (request.center is
  // ignored). PairFinding::predictions empty: not found (PairSearch::best says how near it came).
  // Throws for a model without the finder's head (require_finder).
  PairFinding find(const PredictRequest& pair, const FindOptions& options = {});
  std::vector<PairFinding> find(std::span<const PredictRequest> pairs, const FindOptions& options = {});

  // A batch of pairs, each at its request.center or, where searched[i], found first: one forward
  // pass for the centred pairs (`tensors` as in predict) and one search for the others, the
  // outcomes in the pairs' order (keypose predict's batch mode, the Python module's batches).
  std::vector<PairOutcome> predict_or_find(std::span<const PredictRequest> pairs, const std::vector<bool>& searched,
                                           const FindOptions& options = {}, NetworkTensors* tensors = nullptr);

  // Whether the model has the finder's head (trained with loss_find), and the error naming the
  // model and what to do instead when it has not: give a centre or a box as `instead` words it
  // (the command line's flags by default; the Python module's arguments).
  bool can_find() const { return spec().find_head; }
  void require_finder(std::string_view instead = "--center U,V or --box X,Y,W,H") const;

  int num_keypoints() const { return model_.info.spec.num_kp; }
  const ModelSpec& spec() const { return model_.info.spec; }
  // The training config's model keys (which registered depth a network that reads depth takes).
  const ModelConfig& model_config() const { return model_.info.config.model; }
  // The camera the network was trained for; requests may come from any camera (they are resized).
  const tod::ModelCamera& model_camera() const { return model_.info.config.model_camera; }
  const std::string& device_name() const;
  const std::optional<CadModel>& cad() const { return cad_; }
  // The familiarity check in use (check: none when switched off, or the folder has none for this
  // checkpoint; note: why not, when it was asked for).
  const FamiliarityFile& familiarity() const { return familiarity_; }

 private:
  std::mutex mutex_;
  std::filesystem::path model_dir_;
  std::unique_ptr<Context> ctx_;
  LoadedModel model_;
  std::optional<CadModel> cad_;
  FamiliarityFile familiarity_;
  bool mirror_average_ = false;
};

}  // namespace kp
