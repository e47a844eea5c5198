#include "tags/board.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"
#include "core/unknown_keys.h"

namespace kp {

namespace {

struct FamilyInfo {
  const char* name;
  int width_at_border, total_width, codes;
};
// From the families' generated sources in libapriltag 3.3.
constexpr FamilyInfo kFamilies[] = {
    {"tag36h11", 8, 10, 587}, {"tag36h10", 8, 10, 2320},        {"tag25h9", 7, 9, 35},
    {"tag16h5", 6, 8, 30},    {"tagStandard41h12", 5, 9, 2115}, {"tagStandard52h13", 6, 10, 48714}};

const FamilyInfo& family_info(const std::string& name) {
  for (const auto& f : kFamilies)
    if (name == f.name) return f;
  std::string known;
  for (const auto& f : kFamilies) known += std::string(known.empty() ? "" : ", ") + f.name;
  throw Error(detail::concat("unknown AprilTag family '", name, "'; known: ", known));
}

cv::RotatedRect printed_square(const Board& b, const BoardTag& t) {
  const float side = static_cast<float>(b.tag_size * b.printed_scale());
  return {cv::Point2f(static_cast<float>(t.center.x()), static_cast<float>(t.center.y())), cv::Size2f(side, side),
          static_cast<float>(t.rotation_deg)};
}

}  // namespace

std::pair<int, int> family_cells(const std::string& family) {
  const auto& f = family_info(family);
  return {f.width_at_border, f.total_width};
}

double Board::printed_scale() const {
  const auto [border, total] = family_cells(family);
  return static_cast<double>(total) / border;
}

const BoardTag* Board::find(int id) const {
  for (const auto& t : tags)
    if (t.id == id) return &t;
  return nullptr;
}

std::array<Eigen::Vector3d, 4> Board::corners(std::size_t index) const {
  const BoardTag& t = tags.at(index);
  const double h = tag_size / 2, a = t.rotation_deg * M_PI / 180.0, c = std::cos(a), s = std::sin(a);
  const Eigen::Vector2d local[4] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
  std::array<Eigen::Vector3d, 4> out;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d p(c * local[i].x() - s * local[i].y(), s * local[i].x() + c * local[i].y());
    out[static_cast<std::size_t>(i)] = Eigen::Vector3d(t.center.x() + p.x(), t.center.y() + p.y(), 0);
  }
  return out;
}

Board default_board() {
  Board b;
  const double x = 0.23, y = 0.17;
  const Eigen::Vector2d at[8] = {{-x, y}, {0, y}, {x, y}, {x, 0}, {x, -y}, {0, -y}, {-x, -y}, {-x, 0}};
  for (int i = 0; i < 8; ++i) b.tags.push_back({i, at[i], 0});
  return b;
}

void validate_board(const Board& b, const std::string& name) {
  const FamilyInfo& fam = family_info(b.family);
  KP_REQUIRE(b.tag_size > 0.005 && b.tag_size < 1, name, ": tag_size ", b.tag_size, " m is not a plausible tag size");
  KP_REQUIRE(b.size.x() > 0 && b.size.y() > 0, name, ": board_size must be positive");
  const auto& r = b.texture_region;
  KP_REQUIRE(r[0] < r[2] && r[1] < r[3] && std::abs(r[0]) <= b.size.x() / 2 && std::abs(r[2]) <= b.size.x() / 2 &&
                 std::abs(r[1]) <= b.size.y() / 2 && std::abs(r[3]) <= b.size.y() / 2,
             name, ": texture_region [", r[0], ", ", r[1], ", ", r[2], ", ", r[3],
             "] must be x0 < x1, y0 < y1 on the board");
  KP_REQUIRE(b.tags.size() >= 3, name, ": ", b.tags.size(), " tag(s); a board needs at least 3 for a pose");
  std::set<int> ids;
  const cv::RotatedRect texture(
      cv::Point2f(static_cast<float>((r[0] + r[2]) / 2), static_cast<float>((r[1] + r[3]) / 2)),
      cv::Size2f(static_cast<float>(r[2] - r[0]), static_cast<float>(r[3] - r[1])), 0);
  for (std::size_t i = 0; i < b.tags.size(); ++i) {
    const BoardTag& t = b.tags[i];
    KP_REQUIRE(t.id >= 0 && t.id < fam.codes, name, ": tag id ", t.id, " is not in ", b.family, " (0..", fam.codes - 1,
               ")");
    KP_REQUIRE(ids.insert(t.id).second, name, ": tag id ", t.id, " appears twice");
    const cv::RotatedRect sq = printed_square(b, t);
    cv::Point2f pts[4];
    sq.points(pts);
    for (const auto& p : pts)
      KP_REQUIRE(std::abs(p.x) <= b.size.x() / 2 + 1e-9 && std::abs(p.y) <= b.size.y() / 2 + 1e-9, name, ": tag ", t.id,
                 " at (", t.center.x(), ", ", t.center.y(), ") reaches past the board edge");
    std::vector<cv::Point2f> overlap;
    KP_REQUIRE(cv::rotatedRectangleIntersection(sq, texture, overlap) == cv::INTERSECT_NONE, name, ": tag ", t.id,
               " overlaps the texture region");
    for (std::size_t j = 0; j < i; ++j) {
      overlap.clear();
      KP_REQUIRE(cv::rotatedRectangleIntersection(sq, printed_square(b, b.tags[j]), overlap) == cv::INTERSECT_NONE,
                 name, ": tags ", b.tags[j].id, " and ", t.id,
                 " overlap (their printed squares, quiet border included, are ", b.tag_size * b.printed_scale(),
                 " m wide)");
    }
  }
}

Board parse_board(const std::string& text, const std::string& name, bool lenient, std::vector<std::string>* warnings) {
  const YAML::Node root = parse_yaml(text, name);
  KP_REQUIRE(root.IsMap(), name, ": expected a mapping with family, tag_size, board_size, texture_region, tags");
  Board b;
  b.tags.clear();
  // `tagsize: 0.03` once left the default 0.05 in place without a word.
  check_keys(root, {"family", "tag_size", "board_size", "texture_region", "tags"}, name, "", lenient, warnings);
  try {
    if (root["family"]) b.family = root["family"].as<std::string>();
    if (root["tag_size"]) b.tag_size = root["tag_size"].as<double>();
    if (root["board_size"]) {
      auto v = root["board_size"].as<std::vector<double>>();
      KP_REQUIRE(v.size() == 2, name, ": board_size must be [x, y]");
      b.size = {v[0], v[1]};
    }
    if (root["texture_region"]) {
      auto v = root["texture_region"].as<std::vector<double>>();
      KP_REQUIRE(v.size() == 4, name, ": texture_region must be [x0, y0, x1, y1]");
      b.texture_region = {v[0], v[1], v[2], v[3]};
    }
    KP_REQUIRE(root["tags"] && root["tags"].IsSequence(), name, ": no tags list");
    for (const auto& t : root["tags"]) {
      check_keys(t, {"id", "center", "rotation"}, name, "tags[].", lenient, warnings);
      BoardTag tag;
      tag.id = t["id"].as<int>();
      auto c = t["center"].as<std::vector<double>>();
      KP_REQUIRE(c.size() == 2, name, ": tag ", tag.id, ": center must be [x, y]");
      tag.center = {c[0], c[1]};
      if (t["rotation"]) tag.rotation_deg = t["rotation"].as<double>();
      b.tags.push_back(tag);
    }
  } catch (const YAML::Exception& e) { throw Error(detail::concat(name, ": bad board value (", e.what(), ")")); }
  validate_board(b, name);
  return b;
}

Board read_board(const std::filesystem::path& yaml, bool lenient, std::vector<std::string>* warnings) {
  return parse_board(read_text_file(yaml, "the board file"), yaml.string(), lenient, warnings);
}

void write_board(const std::filesystem::path& yaml, const Board& b) {
  YAML::Emitter e;
  e.SetDoublePrecision(12);  // 0.05, not 0.050000000000000003
  e << YAML::BeginMap;
  e << YAML::Key << "family" << YAML::Value << b.family;
  e << YAML::Key << "tag_size" << YAML::Value << b.tag_size;
  e << YAML::Key << "board_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << b.size.x() << b.size.y()
    << YAML::EndSeq;
  e << YAML::Key << "texture_region" << YAML::Value << YAML::Flow << YAML::BeginSeq << b.texture_region[0]
    << b.texture_region[1] << b.texture_region[2] << b.texture_region[3] << YAML::EndSeq;
  e << YAML::Key << "tags" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : b.tags)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << t.id << YAML::Key << "center"
      << YAML::Value << YAML::Flow << YAML::BeginSeq << t.center.x() << t.center.y() << YAML::EndSeq << YAML::Key
      << "rotation" << YAML::Value << t.rotation_deg << YAML::EndMap;
  e << YAML::EndSeq << YAML::EndMap;
  const std::string text = std::string(e.c_str()) + "\n";
  write_atomically(yaml, [&](std::ostream& out) { out << text; });
}

}  // namespace kp
