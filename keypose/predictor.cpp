#include "keypose/predictor.h"

#include "core/error.h"

namespace kp {

Predictor::Predictor(const std::filesystem::path& model_dir, const PredictorOptions& options)
    : model_dir_(model_dir),
      ctx_(std::make_unique<Context>(ContextOptions{options.device})),
      model_(load_model(*ctx_, model_dir)),
      mirror_average_(options.mirror_average) {
  if (!options.cad.empty()) {
    cad_ = read_cad(options.cad);
    KP_REQUIRE(static_cast<int>(cad_->keypoints.size()) == num_keypoints(), options.cad.string(), " has ",
               cad_->keypoints.size(), " keypoints, the model in ", model_dir.string(), " predicts ", num_keypoints());
  }
  if (options.check_familiarity && spec().densefusion)
    familiarity_.note =
        "no familiarity check: it compares KeyPose's trunk layers, and this model is the RGB-D baseline";
  else if (options.check_familiarity)
    familiarity_ = FamiliarityModel::load(model_dir, model_.info.step, spec().dilations.size());
}

Predictor::~Predictor() = default;

const std::string& Predictor::device_name() const { return ctx_->info().name; }

Prediction Predictor::predict(const PredictRequest& request) {
  return std::move(predict(std::span<const PredictRequest>(&request, 1)).front());
}

std::vector<Prediction> Predictor::predict(std::span<const PredictRequest> requests, NetworkTensors* tensors) {
  const std::lock_guard lock(mutex_);
  const CadModel* cad = cad_ ? &*cad_ : nullptr;
  if (tensors) {
    KP_REQUIRE(!mirror_average_, "predict: the network's tensors are those of one pass; test-time mirroring makes two");
    return predict_batch(*ctx_, *model_.model, model_camera(), requests, cad, tensors);
  }
  return predict_batch_checked(*ctx_, *model_.model, model_camera(), requests, model_.info.config.model.sym, cad,
                               familiarity_.check ? &*familiarity_.check : nullptr, mirror_average_);
}

PairFinding Predictor::find(const PredictRequest& pair, const FindOptions& options) {
  return std::move(find(std::span<const PredictRequest>(&pair, 1), options).front());
}

void Predictor::require_finder(std::string_view instead) const {
  KP_REQUIRE(!spec().densefusion, "the model in ", model_dir_.string(),
             " is the RGB-D baseline (network: densefusion), which has no finder: give the object's ", instead);
  KP_REQUIRE(can_find(), "the model in ", model_dir_.string(),
             " has no finder's head (it was trained without loss_find), so it cannot find the object itself: give "
             "the object's ",
             instead, ", or train with loss_find and negative_crops (README, 'Without a box')");
}

std::vector<PairFinding> Predictor::find(std::span<const PredictRequest> pairs, const FindOptions& options) {
  require_finder();
  const std::lock_guard lock(mutex_);
  return find_and_predict(*ctx_, keypose_network(*model_.model, "finding the object"), model_camera(), pairs, options,
                          model_.info.config.model.sym, cad_ ? &*cad_ : nullptr,
                          familiarity_.check ? &*familiarity_.check : nullptr, mirror_average_);
}

std::vector<PairOutcome> Predictor::predict_or_find(std::span<const PredictRequest> pairs,
                                                    const std::vector<bool>& searched, const FindOptions& options,
                                                    NetworkTensors* tensors) {
  KP_REQUIRE(searched.size() == pairs.size(), "predict_or_find: ", searched.size(), " search flags for ", pairs.size(),
             " pairs");
  std::vector<PredictRequest> at_centre, to_find;
  for (std::size_t i = 0; i < pairs.size(); ++i) (searched[i] ? to_find : at_centre).push_back(pairs[i]);
  std::vector<Prediction> centred;
  std::vector<PairFinding> finds;
  if (!at_centre.empty()) centred = predict(at_centre, tensors);
  if (!to_find.empty()) finds = find(to_find, options);
  std::vector<PairOutcome> out(pairs.size());
  for (std::size_t i = 0, next_centred = 0, next_found = 0; i < pairs.size(); ++i) {
    if (searched[i])
      out[i].finding = std::move(finds[next_found++]);
    else
      out[i].at_centre = std::move(centred[next_centred++]);
  }
  return out;
}

}  // namespace kp
