#include "apps/familiarity_report.h"

#include <cstdio>

#include "core/error.h"
#include "keypose/checkpoint.h"
#include "keypose/familiarity_frames.h"

namespace kp::app {

std::string familiarity_warning(const FamiliarityScore& s) {
  char b[400];
  std::snprintf(b, sizeof b,
                "unlike the training data (trunk features %.2f x their limit, the mirror image's disparity %s): the "
                "keypoints may be far off",
                s.features, s.mirror ? detail::concat(*s.mirror, " x its limit").c_str() : "not measured");
  return b;
}

nlohmann::json familiarity_json(const FamiliarityScore& s) {
  nlohmann::json j{{"unfamiliar", s.unfamiliar()}, {"features", s.features}};
  j["mirror"] = s.mirror ? nlohmann::json(*s.mirror) : nlohmann::json(nullptr);
  return j;
}

bool calibrate_model_folder(Context& ctx, const std::filesystem::path& dir, const tod::Dataset& training, int batch,
                            Progress& progress) {
  LoadedModel m = load_model(ctx, dir);
  try {
    const FamiliarityModel f = calibrate_familiarity(
        ctx, keypose_network(*m.model, "the familiarity check"), m.info.config.model_camera, m.info.config.model.sym,
        training, m.info.step, batch, [&](std::size_t done, std::size_t total) {
          progress.update(static_cast<std::int64_t>(done), static_cast<std::int64_t>(total),
                          "familiarity check: training frames");
        });
    f.write(dir);
    progress.note(detail::concat("familiarity check of ", dir.string(), ": calibrated on ", f.samples(),
                                 " training frames (", FamiliarityModel::kFile, ")"));
    return true;
  } catch (const Error& e) {
    progress.note(detail::concat("familiarity check of ", dir.string(), " not calibrated: ", e.what(),
                                 "; predictions will carry no familiarity score"));
    return false;
  }
}

}  // namespace kp::app
