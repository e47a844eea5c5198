// keypose board: the printable AprilTag board for a real scan. Writes the board picture at a
// given resolution and the board YAML that `keypose label` detects against, with the physical
// sizes to check the print against (printers scale pages unless told not to).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "apps/board_file.h"
#include "apps/commands.h"
#include "core/error.h"
#include "keypose/data/tod_io.h"
#include "synth/scene.h"
#include "tags/board.h"

namespace kp::app {

namespace {

struct BoardOptions {
  std::string out, board, yaml, texture = "pebbles";
  double dpi = 300;
  std::uint64_t seed = 1;
  bool json = false;
};

void run_board(const BoardOptions& o, const GlobalOptions& g) {
  namespace fs = std::filesystem;
  const Board b = o.board.empty() ? default_board() : read_board_file(o.board, g);
  const fs::path png(o.out);
  KP_REQUIRE(png.extension() == ".png", o.out, ": the board picture must be a .png file");
  const fs::path yaml = o.yaml.empty() ? fs::path(png).replace_extension(".yaml") : fs::path(o.yaml);
  for (const fs::path& f : {png, yaml})
    if (f.has_parent_path()) fs::create_directories(f.parent_path());
  const double mpp = 0.0254 / o.dpi;
  const cv::Mat img = synth::Scene::print_board(b, o.texture, o.seed, mpp);
  tod::write_image(png, img);
  write_board(yaml, b);
  const double w_mm = 1000 * img.cols * mpp, h_mm = 1000 * img.rows * mpp;
  if (o.json) {
    std::printf("%s\n", nlohmann::json{{"png", png.string()},
                                       {"yaml", yaml.string()},
                                       {"pixels", {img.cols, img.rows}},
                                       {"dpi", o.dpi},
                                       {"size_mm", {w_mm, h_mm}},
                                       {"tag_mm", 1000 * b.tag_size},
                                       {"tags", b.tags.size()},
                                       {"family", b.family}}
                            .dump(2)
                            .c_str());
    return;
  }
  std::printf("%s: %dx%d px at %.0f dpi = %.1f x %.1f mm, %zu %s tags\n", png.string().c_str(), img.cols, img.rows,
              o.dpi, w_mm, h_mm, b.tags.size(), b.family.c_str());
  std::printf("%s: the board file for `keypose label --board`\n", yaml.string().c_str());
  std::printf(
      "print at 100%% (no fit-to-page); each tag's black square must measure %.1f mm edge to edge,\n"
      "else measure it and put that in tag_size of the YAML.\n",
      1000 * b.tag_size);
}

}  // namespace

void add_board_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<BoardOptions>();
  auto* cmd = app.add_subcommand("board", "The printable AprilTag board (PNG) and its board YAML, for a real scan");
  cmd->add_option("--out", o->out, "Board picture to write (.png)")->required();
  cmd->add_option("--board", o->board, "Board YAML to print (default: 8 tag36h11 tags along the borders)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--yaml", o->yaml, "Where to write the board YAML (default: beside the PNG)");
  cmd->add_option("--texture", o->texture,
                  "Texture in the middle: pebbles, wood, fabric, noise, checker, or an image file");
  cmd->add_option("--dpi", o->dpi, "Print resolution, dots per inch")->check(CLI::Range(50.0, 1200.0));
  cmd->add_option("--seed", o->seed, "Seed of the procedural texture");
  cmd->add_flag("--json", o->json, "Print a JSON summary");
  cmd->callback([o, &global] { run_board(*o, global); });
}

}  // namespace kp::app
