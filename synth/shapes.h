// The synthetic objects, as signed distance functions in the object frame (metres; z up along
// the axis, origin at mid-height on the axis, like the public CAD files): a solid glass ball, a
// bottle (thin-walled shell with shoulder and neck), a cup (open, with a bottom), a mug (a cup
// with a handle on its +y side) and a loving cup (a cup with two handles, +y and -y: the
// symmetric object). Keypoints follow tod_objects: ball: centre; bottle and cup: top and bottom on
// the axis; mug: top, bottom and the outermost point of the handle; loving cup: top, bottom and
// the outermost points of the +y and the -y handle, which a half turn swaps (a config's sym: [2, 3]).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace kp::synth {

enum class ObjectKind { ball, bottle, cup, mug, loving_cup };

struct ObjectParams {
  double radius = 0, height = 0, wall = 0;  // 0: the kind's default
};

class Shape {
 public:
  Shape(ObjectKind kind, ObjectParams params);

  ObjectKind kind() const { return kind_; }
  const std::string& name() const;
  const ObjectParams& params() const { return p_; }
  double sdf(const Eigen::Vector3d& q) const;  // < 0 inside the material
  Eigen::Vector3d normal(const Eigen::Vector3d& q) const;
  // An axis-aligned box holding the object (object frame).
  Eigen::Vector3d box_min() const { return lo_; }
  Eigen::Vector3d box_max() const { return hi_; }
  std::vector<Eigen::Vector3d> keypoints() const;
  // Points on the surface, for a CAD keypoint file.
  std::vector<Eigen::Vector3d> surface_points(int n, std::uint64_t seed) const;

 private:
  ObjectKind kind_;
  ObjectParams p_;
  Eigen::Vector3d lo_, hi_;
};

// "ball", "bottle", "cup", "mug", "loving_cup"; throws kp::Error listing them for another name.
ObjectKind object_kind(const std::string& name);
const std::vector<std::string>& object_names();

// A CAD keypoint file in the public format: "o mesh" with surface points, then one 2 mm cube of 8
// vertices per keypoint ("o kp.000", ...).
void write_cad(const std::filesystem::path& obj, const Shape& shape, int points = 1000, std::uint64_t seed = 1);

}  // namespace kp::synth
