#include "keypose/data/geometry.h"

#include <cmath>

namespace kp::tod {

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Eigen::Matrix4d CameraModel::Q() const {
  Eigen::Matrix4d q;
  q << 1, 0, 0, -cx,  //
      0, 1, 0, -cy,   //
      0, 0, 0, fx,    //
      0, 0, 1.0 / baseline, 0;
  return q;
}

Eigen::Matrix4d CameraModel::P() const {
  Eigen::Matrix4d p;
  p << fx, 0, cx, 0,           //
      0, fy, cy, 0,            //
      0, 0, 0, fx * baseline,  //
      0, 0, 1, 0;
  return p;
}

Eigen::Vector3d CameraModel::uvd_to_xyz(const Eigen::Vector3d& uvd) const {
  const Eigen::Vector4d h = Q() * Eigen::Vector4d(uvd.x(), uvd.y(), uvd.z(), 1.0);
  return h.head<3>() / h.w();
}

Eigen::Vector3d CameraModel::xyz_to_uvd(const Eigen::Vector3d& xyz) const {
  const Eigen::Vector4d h = P() * Eigen::Vector4d(xyz.x(), xyz.y(), xyz.z(), 1.0);
  return h.head<3>() / h.w();
}

Eigen::Matrix4d invert_transform(const Eigen::Matrix4d& t) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
  const Eigen::Matrix3d ri = r.inverse();  // not transpose: a mirrored camera has det(r) = -1 too
  inv.topLeftCorner<3, 3>() = ri;
  inv.topRightCorner<3, 1>() = -ri * t.topRightCorner<3, 1>();
  return inv;
}

Eigen::Matrix4d right_from_left(const Eigen::Matrix4d& left, double baseline) {
  Eigen::Matrix4d r = left;
  r(0, 3) -= baseline;
  return r;
}

Eigen::Vector3d apply(const Eigen::Matrix4d& t, const Eigen::Vector3d& p) {
  return t.topLeftCorner<3, 3>() * p + t.topRightCorner<3, 1>();
}

Eigen::Matrix3d rotation_x(double a) {
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return r;
}

}  // namespace kp::tod
