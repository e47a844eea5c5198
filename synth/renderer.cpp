#include "synth/renderer.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace kp::synth {

namespace {

using V3 = Eigen::Vector3d;

struct Ray {
  V3 o, d;
};

struct Tracer {
  const Scene& s;
  Eigen::Matrix4d world_to_object;
  V3 light;
  V3 box_lo, box_hi;
  std::vector<V3> lamp_centres;  // each lamp on its wall, wherever the wall ended up

  explicit Tracer(const Scene& scene) : s(scene) {
    world_to_object = tod::invert_transform(scene.object_to_world);
    light = scene.light.normalized();
    box_lo = scene.shape.box_min();
    box_hi = scene.shape.box_max();
    const Room& room = scene.room;
    for (const Lamp& l : room.lamps)
      lamp_centres.push_back(l.wall == Lamp::Wall::back   ? V3(l.along, room.wall_back, l.height)
                             : l.wall == Lamp::Wall::left ? V3(-room.wall_x, l.along, l.height)
                                                          : V3(room.wall_x, l.along, l.height));
  }

  Ray to_object(const Ray& r) const {
    return {world_to_object.topLeftCorner<3, 3>() * r.o + world_to_object.topRightCorner<3, 1>(),
            world_to_object.topLeftCorner<3, 3>() * r.d};
  }

  // Ray (object frame) against the bounding box: the parameter range inside, if any.
  bool box(const Ray& r, double& t0, double& t1) const {
    t0 = 0;
    t1 = 1e9;
    for (int i = 0; i < 3; ++i) {
      const double inv = 1.0 / r.d[i];
      double a = (box_lo[i] - r.o[i]) * inv, b = (box_hi[i] - r.o[i]) * inv;
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      if (t0 > t1) return false;
    }
    return true;
  }

  // Sphere tracing in the object frame: the first crossing of the surface after t = 0.
  bool hit_object(const Ray& wr, double& t, V3& p_obj) const {
    if (!s.object) return false;
    const Ray r = to_object(wr);
    double t0, t1;
    if (!box(r, t0, t1)) return false;
    const double start_sign = s.shape.sdf(r.o + t0 * r.d) < 0 ? -1 : 1;
    double tt = t0 + 1e-6;
    for (int i = 0; i < 400 && tt <= t1; ++i) {
      const V3 p = r.o + tt * r.d;
      const double d = s.shape.sdf(p) * start_sign;
      if (d < 2e-6) {
        t = tt;
        p_obj = p;
        return true;
      }
      tt += std::max(d, 1e-5);
    }
    return false;
  }

  // The nearest clutter object along the ray: its parameter, normal and albedo.
  double hit_distractor(const Ray& r, V3& normal, V3& albedo) const {
    double best = 1e9;
    for (const auto& d : s.distractors) {
      double t = 1e9;
      V3 n;
      const V3 o = r.o - d.centre;
      switch (d.kind) {
        case Distractor::Kind::sphere: {
          const double rad = d.half.x(), b = o.dot(r.d), c = o.squaredNorm() - rad * rad, disc = b * b - c;
          if (disc < 0) break;
          const double t0 = -b - std::sqrt(disc);
          if (t0 > 1e-6) {
            t = t0;
            n = (o + t0 * r.d).normalized();
          }
          break;
        }
        case Distractor::Kind::box: {
          double t0 = -1e9, t1 = 1e9;
          int axis = 0;
          for (int i = 0; i < 3; ++i) {
            const double inv = 1.0 / r.d[i];
            double a = (-d.half[i] - o[i]) * inv, b = (d.half[i] - o[i]) * inv;
            if (a > b) std::swap(a, b);
            if (a > t0) {
              t0 = a;
              axis = i;
            }
            t1 = std::min(t1, b);
          }
          if (t0 <= t1 && t0 > 1e-6) {
            t = t0;
            n = V3::Zero();
            n[axis] = r.d[axis] > 0 ? -1 : 1;
          }
          break;
        }
        case Distractor::Kind::cylinder: {  // upright, capped
          const double rad = d.half.x(), hh = d.half.z();
          const double a = r.d.x() * r.d.x() + r.d.y() * r.d.y(), b = o.x() * r.d.x() + o.y() * r.d.y(),
                       c = o.x() * o.x() + o.y() * o.y() - rad * rad;
          if (a > 1e-12 && b * b - a * c >= 0) {
            const double t0 = (-b - std::sqrt(b * b - a * c)) / a;
            const double z = o.z() + t0 * r.d.z();
            if (t0 > 1e-6 && std::abs(z) <= hh) {
              t = t0;
              n = V3(o.x() + t0 * r.d.x(), o.y() + t0 * r.d.y(), 0).normalized();
            }
          }
          if (std::abs(r.d.z()) > 1e-12) {
            const double tc = ((r.d.z() < 0 ? hh : -hh) - o.z()) / r.d.z();
            const V3 q = o + tc * r.d;
            if (tc > 1e-6 && tc < t && q.x() * q.x() + q.y() * q.y() <= rad * rad) {
              t = tc;
              n = V3(0, 0, r.d.z() < 0 ? 1 : -1);
            }
          }
          break;
        }
      }
      if (t < best) {
        best = t;
        normal = n;
        albedo = d.colour;
      }
    }
    return best;
  }

  // The room's walls (Scene::Room), from the floor up; what a ray meets past them is the ceiling
  // light. Lamps glow on the walls they hang on.
  double hit_wall(const Ray& r, V3& albedo) const {
    const Room& room = s.room;
    double best = 1e9;
    V3 colour;
    auto consider = [&](double t, const V3& c) {
      if (t > 1e-6 && t < best && r.o.z() + t * r.d.z() >= -room.floor_depth - 1e-6) {
        best = t;
        colour = c;
      }
    };
    if (r.d.x() > 1e-9) consider((room.wall_x - r.o.x()) / r.d.x(), V3(214, 218, 222));
    if (r.d.x() < -1e-9) consider((-room.wall_x - r.o.x()) / r.d.x(), V3(206, 212, 216));
    if (r.d.y() > 1e-9) consider((room.wall_back - r.o.y()) / r.d.y(), V3(224, 226, 228));
    if (r.d.y() < -1e-9) consider((room.wall_front - r.o.y()) / r.d.y(), V3(200, 204, 208));
    if (best < 1e9) {  // the shading of the wall hit only
      const V3 p = r.o + best * r.d;
      albedo = colour.cwiseProduct(s.wall_tint) * (0.78 + 0.22 * std::exp(-std::max(0.0, p.z())));  // darker up
      for (std::size_t i = 0; i < room.lamps.size(); ++i) {
        const Lamp& l = room.lamps[i];
        albedo += V3::Constant(l.strength * std::exp(-(p - lamp_centres[i]).squaredNorm() / (l.radius * l.radius)));
      }
    }
    return best;
  }

  // The table top (z = 0) or, past its edge, the floor below: the ray's parameter (1e9: neither)
  // and which it is.
  double hit_ground(const Ray& r, bool& on_table) const {
    on_table = false;
    if (r.d.z() > -1e-9) return 1e9;
    const double t = -r.o.z() / r.d.z();
    if (t > 0) {
      const V3 p = r.o + t * r.d;
      const Eigen::Vector4d& b = s.room.table;
      if (p.x() >= b[0] && p.x() <= b[2] && p.y() >= b[1] && p.y() <= b[3]) {
        on_table = true;
        return t;
      }
    }
    const double t_floor = (-s.room.floor_depth - r.o.z()) / r.d.z();
    return t_floor > 0 ? t_floor : 1e9;
  }

  V3 environment(const V3& d) const {
    // A bright room: floor-to-ceiling gradient, a window behind the board for reflections.
    const double up = std::clamp(d.z(), -1.0, 1.0);
    V3 c = V3(200, 205, 210) * (0.8 + 0.2 * up) + V3(30, 25, 20) * std::max(0.0, up);
    if (d.y() > 0.5 && up > 0.05 && up < 0.55 && std::abs(d.x()) < 0.45) c = V3(250, 252, 255);
    return c;
  }

  V3 texel(const cv::Mat& img, double fx, double fy) const {  // bilinear, clamped; fx, fy in pixels
    fx = std::clamp(fx, 0.0, img.cols - 1.001);
    fy = std::clamp(fy, 0.0, img.rows - 1.001);
    const int x = static_cast<int>(fx), y = static_cast<int>(fy);
    const double ax = fx - x, ay = fy - y;
    V3 c = V3::Zero();
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) {
        const cv::Vec3b& v = img.at<cv::Vec3b>(y + j, x + i);
        c += (i ? ax : 1 - ax) * (j ? ay : 1 - ay) * V3(v[0], v[1], v[2]);
      }
    return c;
  }

  // Soft shadow of the object at plane point p, 1 = lit.
  double shadow(const V3& p) const {
    if (!s.object) return 1.0;
    Ray r = to_object({p + light * 1e-4, light});
    double t0, t1;
    if (!box(r, t0, t1)) return 1.0;
    double res = 1.0, t = t0;
    for (int i = 0; i < 64 && t < t1; ++i) {
      const double h = s.shape.sdf(r.o + t * r.d);
      if (h < 1e-5) {
        res = 0;
        break;
      }
      res = std::min(res, 8.0 * h / t);
      t += std::clamp(h, 0.002, 0.02);
    }
    const double depth = s.glass ? 0.3 : 0.7;  // glass lets most of the light through
    return 1.0 - depth * (1.0 - std::clamp(res, 0.0, 1.0));
  }

  V3 plane(const V3& p) const {
    const auto& b = s.board;
    V3 albedo;
    if (std::abs(p.x()) <= b.size.x() / 2 && std::abs(p.y()) <= b.size.y() / 2) {
      albedo = texel(s.board_image, (p.x() + b.size.x() / 2) / s.metres_per_pixel - 0.5,
                     (b.size.y() / 2 - p.y()) / s.metres_per_pixel - 0.5);
    } else {
      const double tile = s.table.cols * 0.001;  // the table texture at 1 mm per pixel, tiled
      double u = std::fmod(p.x() + 1000 * tile, tile) / 0.001, v = std::fmod(p.y() + 1000 * tile, tile) / 0.001;
      albedo = texel(s.table, u, v);
    }
    const double lit = s.ambient + s.light_strength * std::max(0.0, light.z()) * shadow(p);
    return albedo * lit;
  }

  // Light meeting the glass surface (world normal n) along d: Snell's law and Schlick's Fresnel term.
  struct Interface {
    bool entering, total;  // total: total internal reflection (nothing refracted)
    V3 nn;                 // the normal on the side the light comes from
    V3 reflected, refracted;
    double fresnel;  // the reflected share
  };
  Interface interface(const V3& d, const V3& n) const {
    Interface f;
    f.entering = d.dot(n) < 0;
    f.nn = f.entering ? n : V3(-n);
    const double eta = f.entering ? 1.0 / s.ior : s.ior;
    const double cosi = -d.dot(f.nn);
    const double k = 1 - eta * eta * (1 - cosi * cosi);
    f.total = k < 0;
    f.reflected = (d + 2 * cosi * f.nn).normalized();
    if (!f.total) f.refracted = (eta * d + (eta * cosi - std::sqrt(k)) * f.nn).normalized();
    const double r0 = std::pow((1 - s.ior) / (1 + s.ior), 2);
    f.fresnel = f.total ? 1.0 : r0 + (1 - r0) * std::pow(1 - (f.entering ? cosi : std::sqrt(k)), 5);
    return f;
  }

  // Radiance along a world ray; `inside` when the ray starts in the glass.
  V3 trace(const Ray& r, int depth, bool inside) const {
    double t_obj = 1e9;
    V3 p_obj;
    const bool obj = depth < 10 && hit_object(r, t_obj, p_obj);
    bool on_table = false;
    const double t_plane = hit_ground(r, on_table);
    V3 dn, dalbedo;
    const double t_dis = s.distractors.empty() ? 1e9 : hit_distractor(r, dn, dalbedo);
    V3 c;
    if (t_dis < 1e9 && t_dis < t_plane && (!obj || t_dis < t_obj)) {
      c = dalbedo * (s.ambient + s.light_strength * std::max(0.0, dn.dot(light)));
      t_obj = std::min(t_obj, t_dis);  // for the absorption below when seen through the glass
    } else if (obj && t_obj < t_plane) {
      const V3 n_obj = s.shape.normal(p_obj);
      const V3 n = s.object_to_world.topLeftCorner<3, 3>() * n_obj;
      const V3 p = r.o + t_obj * r.d;
      if (!s.glass) {
        const double diffuse = std::max(0.0, n.dot(light));
        const V3 refl = r.d - 2 * r.d.dot(n) * n;
        const double spec = std::pow(std::max(0.0, refl.dot(light)), 40);
        c = V3(190, 196, 205) * (0.35 + 0.65 * diffuse) + V3::Constant(60 * spec);
      } else {
        const Interface f = interface(r.d, n);
        const V3& nn = f.nn;
        c = V3::Zero();
        if (!f.total) c += (1 - f.fresnel) * trace({p - nn * 2e-5, f.refracted}, depth + 1, f.entering);
        if (f.total || depth < 2)
          c += f.fresnel * trace({p + nn * 2e-5, f.reflected}, depth + 1, !f.entering && f.total);
        if (f.entering && depth == 0) c += V3::Constant(700 * std::pow(std::max(0.0, f.reflected.dot(light)), 400));
        // A real glass's surfaces scatter some of the bright room's light (front and back wall).
        if (s.haze > 0 && depth < 3) c += s.haze * V3(212, 216, 220).cwiseProduct(s.wall_tint);
      }
    } else {
      V3 wall = V3::Zero();
      const double t_wall = hit_wall(r, wall);
      if (t_plane < t_wall && t_plane < 1e9)
        c = on_table ? plane(r.o + t_plane * r.d) : V3::Constant(s.room.floor_level * s.ambient);
      else if (t_wall < 1e9)
        c = wall;
      else
        c = environment(r.d);
    }
    if (inside) {  // Beer's law over the path through the glass
      const double len = std::min(t_obj, t_plane);
      c = c.cwiseProduct(
          V3(std::exp(-s.absorption.x() * len), std::exp(-s.absorption.y() * len), std::exp(-s.absorption.z() * len)));
    }
    return c;
  }

  // First-surface depth along the ray (world distance), ignoring the object for `through`.
  double first_depth(const Ray& r, bool through, double& cos_obj, bool& object) const {
    double t_obj = 1e9;
    V3 p_obj, wall = V3::Zero();
    object = !through && hit_object(r, t_obj, p_obj);
    if (object) cos_obj = std::abs(r.d.dot(s.object_to_world.topLeftCorner<3, 3>() * s.shape.normal(p_obj)));
    bool on_table = false;
    const double t_plane = hit_ground(r, on_table);
    V3 dn, dalbedo;
    const double t_dis = s.distractors.empty() ? 1e9 : hit_distractor(r, dn, dalbedo);
    if (object && t_dis < t_obj) object = false;
    const double t = std::min({object ? t_obj : 1e9, t_plane, hit_wall(r, wall), t_dis});
    return t >= 1e9 ? -1 : t;
  }

  // What a time-of-flight camera measures along a ray that meets the glass: the light's optical
  // path (each length inside the glass times its index: the light is slower there) along the
  // refracted path to the first opaque surface, following total internal reflection. -1 where the
  // glass returns nothing: a grazing first surface (cos < 0.35), or light that stays in the glass.
  double tof_range(const Ray& r) const {
    double cos_first = 1;
    bool object = false;
    const double first = first_depth(r, false, cos_first, object);
    if (!object) return first;
    if (cos_first < 0.35) return -1;
    Ray ray = r;
    bool inside = false;
    double range = 0;
    for (int bounce = 0; bounce < 16; ++bounce) {
      double t_obj = 1e9, cos_unused = 1;
      V3 p_obj;
      bool unused = false;
      const bool meets_glass = hit_object(ray, t_obj, p_obj);
      const double t_opaque = first_depth(ray, true, cos_unused, unused);  // board, walls, clutter
      const double index = inside ? s.ior : 1.0;
      // An opaque surface within 0.1 mm past the glass is where the light leaves it (the table under
      // a glass standing on it: past the glass's bottom the next step would start below the table).
      if (!meets_glass || (t_opaque > 0 && t_opaque < t_obj + 1e-4))
        return t_opaque < 0 ? -1 : range + index * t_opaque;
      range += index * t_obj;
      const Interface f = interface(ray.d, s.object_to_world.topLeftCorner<3, 3>() * s.shape.normal(p_obj));
      const V3 p = ray.o + t_obj * ray.d;
      if (f.total) {
        ray = {p + f.nn * 2e-5, f.reflected};
      } else {
        ray = {p - f.nn * 2e-5, f.refracted};
        inside = f.entering;
      }
    }
    return -1;
  }
};

}  // namespace

RenderResult render(const Scene& scene, const View& view, const RenderOptions& opt) {
  const Tracer tr(scene);
  const auto& cam = view.camera;
  const Eigen::Matrix3d r = view.world_to_camera.topLeftCorner<3, 3>();
  const V3 origin = -r.transpose() * view.world_to_camera.topRightCorner<3, 1>();
  RenderResult out;
  if (opt.image) out.image.create(cam.resy, cam.resx, CV_8UC3);
  out.mask = cv::Mat::zeros(cam.resy, cam.resx, CV_8UC1);
  if (opt.depth != DepthKind::none) out.depth = cv::Mat::zeros(cam.resy, cam.resx, CV_32F);
  cv::Mat radiance;
  if (opt.image) radiance.create(cam.resy, cam.resx, CV_32FC3);
  for (int y = 0; y < cam.resy; ++y)
    for (int x = 0; x < cam.resx; ++x) {
      const V3 dc((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0);
      const V3 dir = (r.transpose() * dc).normalized();
      const Ray ray{origin, dir};
      double t_obj;
      V3 p_obj;
      if (tr.hit_object(ray, t_obj, p_obj)) {
        bool on_table = false;
        double t_plane = tr.hit_ground(ray, on_table);
        V3 dn, dalbedo;
        if (!scene.distractors.empty()) t_plane = std::min(t_plane, tr.hit_distractor(ray, dn, dalbedo));
        if (t_obj < t_plane) out.mask.at<uchar>(y, x) = 255;
      }
      if (opt.image) {
        const V3 c = scene.exposure * tr.trace(ray, 0, false);
        radiance.at<cv::Vec3f>(y, x) =
            cv::Vec3f(static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()));
      }
      if (opt.depth != DepthKind::none) {
        double cosv = 1;
        bool object = false;
        const double t = opt.depth == DepthKind::tof ? tr.tof_range(ray) : tr.first_depth(ray, false, cosv, object);
        // The range along the pixel's ray -> z, as the sensor converts it (the path's bends unknown to it).
        out.depth.at<float>(y, x) = t < 0 ? 0.0f : static_cast<float>(t * dc.z() / dc.norm());
      }
    }
  if (opt.image) {
    if (opt.lens_blur > 0) cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), opt.lens_blur);
    radiance.convertTo(out.image, CV_8UC3);
  }
  return out;
}

}  // namespace kp::synth
