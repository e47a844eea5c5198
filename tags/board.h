// The AprilTag board a scan is made on, as a YAML file (what `keypose synth` prints on and
// `keypose label` detects):
//
//   family: tag36h11
//   tag_size: 0.05                  # metres: edge of the tag's outer black square
//   board_size: [0.56, 0.44]        # metres, x by y, centred on the board origin
//   texture_region: [-0.19, -0.13, 0.19, 0.13]   # x0, y0, x1, y1: the printed texture
//   tags:
//     - {id: 0, center: [-0.23, 0.17], rotation: 0}   # metres, degrees about +z
//
// The board frame is the world frame of a scan: origin at the board centre, x and y in its plane,
// z up out of it. A tag's corners are listed in the order the AprilTag detector reports them
// (its p[0..3]): with the tag upright (its image "up" along the tag's +y), bottom-left,
// bottom-right, top-right, top-left — the order SOLVEPNP_IPPE_SQUARE expects.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace kp {

struct BoardTag {
  int id = 0;
  Eigen::Vector2d center{0, 0};  // metres
  double rotation_deg = 0;
};

struct Board {
  std::string family = "tag36h11";
  double tag_size = 0.05;
  Eigen::Vector2d size{0.56, 0.44};
  Eigen::Vector4d texture_region{-0.19, -0.13, 0.19, 0.13};
  std::vector<BoardTag> tags;

  // Corners of tag `index` (into tags) in board coordinates (z = 0), detector order.
  std::array<Eigen::Vector3d, 4> corners(std::size_t index) const;
  // The tag's full printed square (quiet white border included) as a multiple of tag_size, for
  // the family's cell counts: total_width / width_at_border (10/8 for tag36h11).
  double printed_scale() const;
  const BoardTag* find(int id) const;
};

// The paper's kind of board: 8 tag36h11 tags (ids 0-7) along the borders of a 0.56 x 0.44 m
// board around a 0.38 x 0.26 m texture.
Board default_board();

// Cell counts of the supported families: {width_at_border, total_width}. Throws for an unknown
// family name, listing the known ones.
std::pair<int, int> family_cells(const std::string& family);

// Reads and validates (tags on the board, none overlapping another or the texture, ids unique
// and within the family). Errors name the file and the tag.
// Unknown keys are errors naming the closest known key; `lenient` makes them warnings.
Board read_board(const std::filesystem::path& yaml, bool lenient = false, std::vector<std::string>* warnings = nullptr);
Board parse_board(const std::string& yaml, const std::string& name, bool lenient = false,
                  std::vector<std::string>* warnings = nullptr);
void validate_board(const Board& b, const std::string& name);
void write_board(const std::filesystem::path& yaml, const Board& b);

}  // namespace kp
