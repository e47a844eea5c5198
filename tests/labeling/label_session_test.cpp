// The labeling page's session without HTTP, on the shared synthetic scan: live triangulation
// reprojects each keypoint into every view where the truth projects it (clicked or not), a wrong
// click is flagged by keypoint and view, saves are refused for another scan or a stale page and
// leave the file untouched then, and bad requests are RequestErrors with the HTTP status to send.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "labeling/label_session.h"
#include "labeling/select.h"
#include "tests/expect_error.h"
#include "tests/labeling/synthetic_scan.h"

namespace kp::label {
namespace {

using test::expect_error;

class Session : public Synthetic {
 protected:
  void SetUp() override {
    clicks_ = fs::temp_directory_path() / "keypose_session_test" / "clicks.json";
    fs::remove_all(clicks_.parent_path());
    views_ = select_views(*poses_, 6);
  }
  void TearDown() override { fs::remove_all(clicks_.parent_path()); }

  LabelSession make(int keypoints = 0) const {
    SessionOptions o;
    o.clicks = clicks_;
    o.keypoints = keypoints ? keypoints : static_cast<int>((*truth_)["keypoints_world"].size());
    return LabelSession(*scan_, *poses_, views_, o);
  }
  // Keypoint k in frame `id`'s left image, from truth.json with the pinhole model written out here.
  static Eigen::Vector2d truth_pixel(const std::string& id, std::size_t k) {
    for (const auto& f : (*truth_)["frames"]) {
      if (f["id"] != id) continue;
      const Eigen::Matrix4d m = matrix(f["world_to_left"]);
      const auto& x = (*truth_)["keypoints_world"][k];
      const Eigen::Vector3d c = m.topLeftCorner<3, 3>() * Eigen::Vector3d(x[0], x[1], x[2]) + m.topRightCorner<3, 1>();
      const auto& cam = scan_->camera;
      return {cam.fx * c.x() / c.z() + cam.cx, cam.fy * c.y() / c.z() + cam.cy};
    }
    ADD_FAILURE() << "no frame " << id;
    return {};
  }
  // True clicks in the first `n` views, `offset` added to keypoint `bad_k` in view `bad_view`.
  nlohmann::json request(std::size_t n, std::size_t bad_view = 99, std::size_t bad_k = 0,
                         Eigen::Vector2d offset = {0, 0}) const {
    const std::size_t kps = (*truth_)["keypoints_world"].size();
    nlohmann::json views = nlohmann::json::array();
    for (std::size_t i = 0; i < n; ++i) {
      nlohmann::json pts = nlohmann::json::array();
      for (std::size_t k = 0; k < kps; ++k) {
        const Eigen::Vector2d p =
            truth_pixel(views_[i], k) + (i == bad_view && k == bad_k ? offset : Eigen::Vector2d(0, 0));
        pts.push_back({p.x(), p.y()});
      }
      views.push_back({{"frame", views_[i]}, {"image", "left"}, {"points", pts}});
    }
    return {{"clicks", {{"format", "keypose-clicks"}, {"version", 1}, {"keypoints", kps}, {"views", views}}}};
  }
  static std::string text(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  template <class F>
  static void expect_status(F&& f, int status, const std::string& part) {
    try {
      f();
      ADD_FAILURE() << "no RequestError; expected " << status << " with '" << part << "'";
    } catch (const RequestError& e) {
      EXPECT_EQ(e.status, status) << e.what();
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  }

  fs::path clicks_;
  std::vector<std::string> views_;
};

TEST_F(Session, ReprojectsEachKeypointIntoEveryViewWhereTheTruthIs) {
  const LabelSession s = make();
  const nlohmann::json r = s.triangulate(request(3));  // three views clicked, three not yet
  EXPECT_TRUE(r["accepted"].get<bool>()) << r.dump();
  EXPECT_TRUE(r["flagged"].empty()) << r.dump();
  ASSERT_EQ(r["keypoints"].size(), (*truth_)["keypoints_world"].size());
  for (const auto& k : r["keypoints"]) {
    ASSERT_TRUE(k["ok"].get<bool>()) << k.dump();
    EXPECT_EQ(k["clicks"], 3);
    EXPECT_LT(k["rmse_px"].get<double>(), 0.05);
    ASSERT_EQ(k["reprojections"].size(), views_.size());
    for (const auto& v : views_) {
      const auto& uv = k["reprojections"][v + "_L"];
      const Eigen::Vector2d truth = truth_pixel(v, k["index"].get<std::size_t>());
      EXPECT_LT((Eigen::Vector2d(uv[0], uv[1]) - truth).norm(), 0.3) << "keypoint " << k["index"] << " view " << v;
    }
  }
}

TEST_F(Session, AWrongClickIsFlaggedByKeypointAndView) {
  const LabelSession s = make();
  const nlohmann::json r = s.triangulate(request(6, 3, 1, {20, -12}));
  ASSERT_EQ(r["flagged"].size(), 1u) << r.dump();
  EXPECT_EQ(r["flagged"][0]["keypoint"], 1);
  EXPECT_EQ(r["flagged"][0]["view"], views_[3] + "_L");
  EXPECT_GT(r["flagged"][0]["residual_px"].get<double>(), 15);
  EXPECT_FALSE(r["accepted"].get<bool>());
  EXPECT_NE(r["rejection"].get<std::string>().find("frame " + views_[3]), std::string::npos) << r["rejection"];
  // One keypoint with one view: not triangulated, said so; not an error.
  const nlohmann::json one = s.triangulate(request(1));
  EXPECT_FALSE(one["keypoints"][0]["ok"].get<bool>());
  EXPECT_NE(one["keypoints"][0]["problem"].get<std::string>().find("at least 2"), std::string::npos);
}

TEST_F(Session, SavesAreRefusedForAnotherScanOrAStalePageAndLeaveTheFileAlone) {
  LabelSession s = make();
  EXPECT_EQ(s.session()["revision"], "none");
  nlohmann::json save = request(4);
  save["scan_id"] = s.scan_id();
  save["revision"] = "none";
  const nlohmann::json r = s.save(save);
  EXPECT_EQ(r["views"], 4);
  const std::string written = text(clicks_);
  EXPECT_EQ(r["revision"], content_revision(written));
  const Clicks back = read_clicks(clicks_);
  ASSERT_EQ(back.views.size(), 4u);
  EXPECT_LT((*back.views[2].points[1] - truth_pixel(views_[2], 1)).norm(), 1e-9);

  expect_status([&] { s.save(save); }, 409, "saved from another page");  // "none" is stale now
  nlohmann::json other = save;
  other["scan_id"] = "/some/other/scan";
  other["revision"] = r["revision"];
  expect_status([&] { s.save(other); }, 409, "the server labels");
  EXPECT_EQ(text(clicks_), written);

  // A page with the current revision saves; views without any point are not written.
  save = request(2);
  save["scan_id"] = s.scan_id();
  save["revision"] = r["revision"];
  save["clicks"]["views"].push_back(
      {{"frame", views_[5]}, {"points", std::vector<std::nullptr_t>((*truth_)["keypoints_world"].size(), nullptr)}});
  EXPECT_EQ(s.save(save)["views"], 2);
  EXPECT_EQ(read_clicks(clicks_).views.size(), 2u);
  EXPECT_EQ(s.session()["clicks"]["views"].size(), 2u);  // a reload sees them
}

TEST_F(Session, BadRequestsCarryTheirHttpStatus) {
  const LabelSession s = make();
  expect_status([] { parse_request_body("text/plain", "{}"); }, 415, "must be JSON");
  expect_status([] { parse_request_body("application/json", "{\"clicks\": "); }, 400, "not valid JSON");
  expect_status([&] { s.triangulate(nlohmann::json::array()); }, 400, "no \"clicks\"");
  nlohmann::json r = request(2);
  const std::size_t kps = (*truth_)["keypoints_world"].size();
  r["clicks"]["keypoints"] = kps + 1;
  expect_status([&] { s.triangulate(r); }, 400, detail::concat("has ", kps, " points for ", kps + 1, " keypoints"));
  r = request(2);
  r["clicks"]["views"][1]["frame"] = views_[0];
  expect_status([&] { s.triangulate(r); }, 400, "view " + views_[0] + "_L twice");
  r = request(2);
  const std::string unselected = poses_->frames[0].id == views_[0] ? poses_->frames[1].id : poses_->frames[0].id;
  bool in_views = std::find(views_.begin(), views_.end(), unselected) != views_.end();
  if (!in_views) {
    r["clicks"]["views"][1]["frame"] = unselected;
    expect_status([&] { s.triangulate(r); }, 400, "not one of the page's views");
  }
  r = request(2);
  r["clicks"]["views"][0]["points"][0] = {5000.0, 10.0};
  expect_status([&] { s.triangulate(r); }, 400, "lies outside the scan's");
  r = request(2);
  r["clicks"]["views"][0]["points"][0] = {"a", 10.0};
  expect_status([&] { s.triangulate(r); }, 400, "a point must be [u, v] or null");
  expect_status([&] { s.image("999999_L"); }, 404, "no view 999999_L");
  EXPECT_EQ(s.image(views_[1] + "_L"), scan_->find(views_[1])->left);
}

TEST_F(Session, SavedClicksKeepTheirFramesAndTheirKeypointCount) {
  Clicks c{2,
           {{poses_->frames[0].id, false, {Eigen::Vector2d(100, 100), std::nullopt}},
            {views_[0], true, {Eigen::Vector2d(90, 100), Eigen::Vector2d(90, 140)}}}};
  fs::create_directories(clicks_.parent_path());
  write_clicks(clicks_, c);
  const nlohmann::json j = make(2).session();
  std::vector<std::string> keys;
  for (const auto& v : j["views"]) keys.push_back(v["key"]);
  EXPECT_NE(std::find(keys.begin(), keys.end(), views_[0] + "_R"), keys.end()) << j["views"].dump();
  EXPECT_NE(std::find(keys.begin(), keys.end(), poses_->frames[0].id + "_L"), keys.end()) << j["views"].dump();
  EXPECT_EQ(j["clicks"]["views"].size(), 2u);
  expect_error([&] { make(3); }, {clicks_.string(), "has 2 keypoints per view, but 3 were asked for"});
}

}  // namespace
}  // namespace kp::label
