// What a synthetic scan shows: the board (tags and texture printed on it) lying on a table in
// the z = 0 plane, one object standing on it, a light, and a room around it for reflections.
#pragma once

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <vector>

#include "synth/shapes.h"
#include "synth/texture.h"
#include "tags/board.h"

namespace kp::synth {

// An opaque clutter object standing on the board (world frame, z up): a sphere, a box or an
// upright cylinder, diffuse, in one colour.
struct Distractor {
  enum class Kind { sphere, box, cylinder } kind = Kind::box;
  Eigen::Vector3d centre{0, 0, 0};
  Eigen::Vector3d half{0.02, 0.02, 0.02};  // sphere: half.x() is the radius; cylinder: x radius, z half-height
  Eigen::Vector3d colour{120, 120, 120};   // BGR albedo, 0..255
};

// A lamp in view: a soft bright spot on one of the room's walls (a lamp shining on the capture
// booth's wall), which the glass and the board reflect.
struct Lamp {
  enum class Wall { back, left, right } wall = Wall::back;
  double along = 0, height = 0.5;  // m: along the wall (x on the back wall, y on the sides) and above the board
  double radius = 0.15;            // m, where the glow falls to 1/e
  double strength = 0;             // radiance added at the centre (0..255 scale; more saturates)
};

// The room around the board (world frame, the board at z = 0): walls at x = +-wall_x, y = wall_back
// (behind the board as first seen) and y = wall_front; the table top spans `table` (x0, y0, x1,
// y1), past its edge the floor lies floor_depth below. The defaults are the room `keypose synth`
// has always rendered (a table without edges); a capture booth has walls close to the board.
struct Room {
  double wall_x = 1.0, wall_back = 0.45, wall_front = -1.2;
  Eigen::Vector4d table{-1e3, -1e3, 1e3, 1e3};
  double floor_depth = 0.75, floor_level = 50;  // floor albedo, grey 0..255
  std::vector<Lamp> lamps;
};

struct Scene {
  Board board;
  cv::Mat board_image;  // BGR, covering board.size, row 0 at +y
  double metres_per_pixel = 0.0005;
  cv::Mat table;  // BGR, tiled on the plane around the board
  Shape shape{ObjectKind::bottle, {}};
  Eigen::Matrix4d object_to_world = Eigen::Matrix4d::Identity();
  bool glass = true;   // false: the opaque twin (diffuse)
  bool object = true;  // false: the object taken away (object-free frames: the same board, room and clutter)
  double ior = 1.5;
  Eigen::Vector3d absorption{1.5, 0.6, 1.2};  // per metre inside the glass, B G R: a faint tint
  double haze = 0;  // the room's light each glass surface scatters to the eye (dust, wear, fingerprints), 0..1
  Eigen::Vector3d light{0.35, -0.45, 0.82};      // towards the light (normalised on use)
  double ambient = 0.62, light_strength = 0.38;  // plane shading: ambient + strength * cos * shadow
  double exposure = 1.0;                         // scales the traced radiance (camera exposure)
  Eigen::Vector3d wall_tint{1, 1, 1};            // per-channel factor on the room's walls
  Room room;
  std::vector<Distractor> distractors;

  // Board printed from its tags and texture, `texture` a name or image path (see texture.h).
  static cv::Mat print_board(const Board& b, const std::string& texture, std::uint64_t seed, double metres_per_pixel,
                             const MatTone& tone = {});
};

}  // namespace kp::synth
