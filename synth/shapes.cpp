#include "synth/shapes.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace kp::synth {

namespace {

using V3 = Eigen::Vector3d;

// Capped cylinder about z: radius r, half-height h, centred at z = c.
double cylinder(const V3& p, double r, double h, double c) {
  const double dx = std::hypot(p.x(), p.y()) - r, dz = std::abs(p.z() - c) - h;
  return std::min(std::max(dx, dz), 0.0) + std::hypot(std::max(dx, 0.0), std::max(dz, 0.0));
}

double smooth_min(double a, double b, double k) {
  const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  return b + (a - b) * h - k * h * (1 - h);
}

// Open-topped cup: outer wall from -h/2 to h/2, cavity from the bottom's thickness up.
double cup(const V3& p, double r, double h, double wall) {
  const double outer = cylinder(p, r, h / 2, 0);
  const double bottom = -h / 2 + wall * 1.5;
  const double inner = cylinder(p, r - wall, h, bottom + h);
  return std::max(outer, -inner);
}

// The mug's handle: a vertical ring (axis along x) on the +y side, outside the cup wall only.
struct Handle {
  double y, z, major, tube;
};
Handle mug_handle(double r, double h) { return {r, 0.05 * h, 0.3 * h, 0.07 * h}; }

}  // namespace

const std::vector<std::string>& object_names() {
  static const std::vector<std::string> n{"ball", "bottle", "cup", "mug", "loving_cup"};
  return n;
}

ObjectKind object_kind(const std::string& name) {
  const auto& n = object_names();
  for (std::size_t i = 0; i < n.size(); ++i)
    if (name == n[i]) return static_cast<ObjectKind>(i);
  std::string known;
  for (std::size_t i = 0; i < n.size(); ++i) known += (i ? (i + 1 == n.size() ? " or " : ", ") : "") + n[i];
  throw Error(detail::concat("unknown object '", name, "': use ", known));
}

Shape::Shape(ObjectKind kind, ObjectParams p) : kind_(kind), p_(p) {
  const ObjectParams def[] = {
      {0.030, 0.060, 0}, {0.022, 0.090, 0.0025}, {0.040, 0.075, 0.003}, {0.038, 0.085, 0.004}, {0.036, 0.080, 0.004}};
  const ObjectParams& d = def[static_cast<int>(kind)];
  if (p_.radius <= 0) p_.radius = d.radius;
  if (p_.height <= 0) p_.height = kind == ObjectKind::ball ? 2 * p_.radius : d.height;
  if (p_.wall <= 0) p_.wall = d.wall;
  if (kind == ObjectKind::ball) p_.height = 2 * p_.radius;
  KP_REQUIRE(p_.radius >= 0.005 && p_.radius <= 0.2 && p_.height >= 0.01 && p_.height <= 0.4, name(), ": radius ",
             p_.radius, " m and height ", p_.height, " m are outside 5-200 mm and 10-400 mm");
  KP_REQUIRE(kind == ObjectKind::ball || (p_.wall >= 0.0005 && p_.wall < p_.radius / 2), name(), ": wall ", p_.wall,
             " m must be between 0.5 mm and half the radius");
  const double r = p_.radius, h = p_.height;
  lo_ = V3(-r, -r, -h / 2) - V3::Constant(0.002);
  hi_ = V3(r, r, h / 2) + V3::Constant(0.002);
  if (kind == ObjectKind::mug || kind == ObjectKind::loving_cup) {
    const Handle hd = mug_handle(r, h);
    hi_.y() = hd.y + hd.major + hd.tube + 0.002;
    if (kind == ObjectKind::loving_cup) lo_.y() = -hi_.y();
  }
}

const std::string& Shape::name() const { return object_names()[static_cast<std::size_t>(kind_)]; }

double Shape::sdf(const V3& q) const {
  const double r = p_.radius, h = p_.height, w = p_.wall;
  switch (kind_) {
    case ObjectKind::ball:
      return q.norm() - r;
    case ObjectKind::bottle: {
      // Body up to 62% of the height, a neck of 42% the radius above, blended into a shoulder;
      // hollow with walls of thickness w.
      const double body_top = -h / 2 + 0.62 * h;
      const double body = cylinder(q, r - 0.2 * r, (0.62 * h) / 2 - 0.2 * r, -h / 2 + 0.31 * h) - 0.2 * r;
      const double neck = cylinder(q, 0.42 * r, (h / 2 - body_top) / 2 + 0.15 * r, (body_top + h / 2) / 2 - 0.15 * r);
      const double solid = smooth_min(body, neck, 0.35 * r);
      return std::abs(solid + w / 2) - w / 2;
    }
    case ObjectKind::cup:
      return cup(q, r, h, w);
    case ObjectKind::mug:
    case ObjectKind::loving_cup: {
      const Handle hd = mug_handle(r, h);
      // The loving cup's -y handle is the +y one mirrored.
      const double y = kind_ == ObjectKind::loving_cup ? std::abs(q.y()) : q.y();
      const double ring = std::hypot(std::hypot(y - hd.y, q.z() - hd.z) - hd.major, q.x()) - hd.tube;
      const double handle = std::max(ring, r - w - y);  // only outside the inner wall
      return std::min(cup(q, r, h, w), handle);
    }
  }
  return 1e9;
}

V3 Shape::normal(const V3& q) const {
  const double e = 1e-5;
  const V3 g(sdf(q + V3(e, 0, 0)) - sdf(q - V3(e, 0, 0)), sdf(q + V3(0, e, 0)) - sdf(q - V3(0, e, 0)),
             sdf(q + V3(0, 0, e)) - sdf(q - V3(0, 0, e)));
  const double n = g.norm();
  return n > 0 ? V3(g / n) : V3(0, 0, 1);
}

std::vector<V3> Shape::keypoints() const {
  const double h = p_.height;
  switch (kind_) {
    case ObjectKind::ball:
      return {V3::Zero()};
    case ObjectKind::bottle:
    case ObjectKind::cup:
      return {V3(0, 0, h / 2), V3(0, 0, -h / 2)};
    case ObjectKind::mug: {
      const Handle hd = mug_handle(p_.radius, h);
      return {V3(0, 0, h / 2), V3(0, 0, -h / 2), V3(0, hd.y + hd.major, hd.z)};
    }
    case ObjectKind::loving_cup: {
      const Handle hd = mug_handle(p_.radius, h);
      return {V3(0, 0, h / 2), V3(0, 0, -h / 2), V3(0, hd.y + hd.major, hd.z), V3(0, -(hd.y + hd.major), hd.z)};
    }
  }
  return {};
}

std::vector<V3> Shape::surface_points(int n, std::uint64_t seed) const {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(lo_.x(), hi_.x()), uy(lo_.y(), hi_.y()), uz(lo_.z(), hi_.z());
  std::vector<V3> pts;
  for (int tries = 0; static_cast<int>(pts.size()) < n && tries < n * 200; ++tries) {
    V3 p(ux(rng), uy(rng), uz(rng));
    if (std::abs(sdf(p)) > 0.01) continue;
    for (int i = 0; i < 4; ++i) p -= sdf(p) * normal(p);  // project onto the surface
    if (std::abs(sdf(p)) < 1e-5) pts.push_back(p);
  }
  return pts;
}

void write_cad(const std::filesystem::path& obj, const Shape& shape, int points, std::uint64_t seed) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(6);
  s << "# " << shape.name() << " made by keypose synth: surface points, then a 2 mm cube per keypoint\no mesh\n";
  for (const auto& p : shape.surface_points(points, seed)) s << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
  const auto kps = shape.keypoints();
  for (std::size_t k = 0; k < kps.size(); ++k) {
    char name[32];  // room for any size_t
    std::snprintf(name, sizeof name, "kp.%03zu", k);
    s << "o " << name << "\n";
    for (int c = 0; c < 8; ++c) {
      const V3 v = kps[k] + 0.001 * V3((c & 4) ? 1 : -1, (c & 1) ? 1 : -1, (c & 2) ? -1 : 1);
      s << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
    }
  }
  const std::string text = s.str();
  write_atomically(obj, [&](std::ostream& out) { out << text; });
}

}  // namespace kp::synth
