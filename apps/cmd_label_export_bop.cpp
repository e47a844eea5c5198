// keypose label export-bop: a labelled sequence as a BOP dataset scene (labeling/bop_export.h).
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "labeling/bop_export.h"

namespace kp::app {

void add_label_export_bop_command(CLI::App& label) {
  struct Options {
    label::BopExportOptions bop;
    std::string sequence, cad, out, depth_dir;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = label.add_subcommand("export-bop", "8. A labelled sequence as a BOP scene (for the BOP toolkit)");
  cmd->add_option("--sequence", o->sequence, "Labelled TOD sequence folder (from propagate)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--cad", o->cad, "CAD keypoint file (.obj) of the object: the poses and models/")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "BOP dataset folder (created; other scenes and models are kept)")->required();
  cmd->add_option("--depth-dir", o->depth_dir, "Folder of <frame id>.png depth images (16-bit mm, warp-depth)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--split", o->bop.split, "Split folder (default: test)");
  cmd->add_option("--scene-id", o->bop.scene_id, "Scene id (default: 1)")->check(CLI::Range(0, 999999));
  cmd->add_option("--obj-id", o->bop.obj_id, "Object id (default: 1)")->check(CLI::Range(1, 999999));
  cmd->add_flag("--overwrite", o->bop.overwrite, "Replace an existing scene of that id");
  cmd->add_flag("--json", o->json, "Print the report as JSON");
  cmd->callback([o] {
    o->bop.sequence = o->sequence;
    o->bop.cad = o->cad;
    o->bop.out = o->out;
    o->bop.depth_dir = o->depth_dir;
    const label::BopExportReport r = label::export_bop(o->bop);
    if (o->json) {
      std::printf("%s\n", nlohmann::json{{"scene", r.scene_dir.string()},
                                         {"images", r.images},
                                         {"depth_images", r.depth_images},
                                         {"worst_fit_rms_mm", r.worst_fit_rms_mm}}
                              .dump(2)
                              .c_str());
      return;
    }
    std::printf("%s: %d images (%d with depth); pose fits to the keypoints within %.2f mm rms\n",
                r.scene_dir.string().c_str(), r.images, r.depth_images, r.worst_fit_rms_mm);
  });
}

}  // namespace kp::app
