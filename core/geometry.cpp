#include "core/geometry.h"

#include <algorithm>
#include <limits>

#include "core/error.h"

namespace kp {

Eigen::Vector3d camera_centre(const Eigen::Matrix4d& w2c) {
  return -w2c.topLeftCorner<3, 3>().transpose() * w2c.topRightCorner<3, 1>();
}

std::vector<std::size_t> farthest_point_sampling(const std::vector<Eigen::Vector3d>& points, std::size_t first,
                                                 std::size_t count, const std::vector<bool>& allowed) {
  const std::size_t n = points.size();
  KP_REQUIRE(first < n, "farthest-point sampling: start ", first, " of ", n, " point(s)");
  KP_REQUIRE(allowed.empty() || allowed.size() == n, "farthest-point sampling: ", allowed.size(), " flags for ", n,
             " points");
  std::vector<std::size_t> chosen{first};
  std::vector<bool> taken(n, false);
  taken[first] = true;
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  while (chosen.size() < count) {
    std::size_t best = n;
    for (std::size_t i = 0; i < n; ++i) {
      dist[i] = std::min(dist[i], (points[i] - points[chosen.back()]).norm());
      if (!taken[i] && (allowed.empty() || allowed[i]) && (best == n || dist[i] > dist[best])) best = i;
    }
    if (best == n) break;
    chosen.push_back(best);
    taken[best] = true;
  }
  return chosen;
}

std::vector<std::size_t> views_to_click(const std::vector<Eigen::Vector3d>& centres, std::size_t count,
                                        const std::vector<bool>& allowed) {
  auto ok = [&](std::size_t i) { return allowed.empty() || allowed[i]; };
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < centres.size(); ++i)
    if (ok(i)) mean += centres[i], ++n;
  if (n == 0) return {};
  mean /= static_cast<double>(n);
  std::size_t first = centres.size();
  for (std::size_t i = 0; i < centres.size(); ++i)
    if (ok(i) && (first == centres.size() || (centres[i] - mean).norm() < (centres[first] - mean).norm())) first = i;
  return farthest_point_sampling(centres, first, count, allowed);
}

}  // namespace kp
