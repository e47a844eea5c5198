// The depth sensor's model (synth/depth_sensor.h) against what it states: the noise's sd at each
// distance, holes and flying pixels at depth edges and nowhere else, the range, the dropout, and
// one seed one reading; a glass's silhouette an edge too. The time-of-flight path through glass
// against a worked value. Then a scan's registered depth: the opaque twin's on the object, the
// background through the glass in the transparent one, the silhouette an edge in both, the same
// elsewhere.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "keypose/data/depth_io.h"
#include "keypose/data/tod_io.h"
#include "synth/depth_sensor.h"
#include "synth/renderer.h"
#include "synth/scan.h"

namespace kp::synth {
namespace {

namespace fs = std::filesystem;

TEST(DepthSensor, NoiseGrowsWithTheSquareOfTheDistance) {
  const DepthSensor s;
  for (const double z : {0.5, 1.0, 2.0}) {
    const cv::Mat plane(300, 400, CV_32F, cv::Scalar(z));
    const cv::Mat r = sense_depth(plane, s, 7);
    double sum = 0, sum2 = 0;
    int n = 0;
    for (int y = 0; y < r.rows; ++y)
      for (int x = 0; x < r.cols; ++x) {
        const double v = r.at<float>(y, x);
        if (v == 0) continue;
        sum += v - z;
        sum2 += (v - z) * (v - z);
        ++n;
      }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double want = s.noise_floor + s.noise_quadratic * z * z;
    EXPECT_NEAR(sd, want, 0.03 * want) << "at " << z << " m";
    EXPECT_NEAR(mean, 0, 0.05 * want) << "at " << z << " m: no bias";
    EXPECT_NEAR(1 - n / double(r.total()), s.dropout, 0.003) << "at " << z << " m: only the speckle's dropout";
  }
}

TEST(DepthSensor, EdgesBecomeHolesOrFlyingPixelsAndNothingElseChanges) {
  DepthSensor s;
  s.noise_floor = s.noise_quadratic = s.dropout = 0;
  cv::Mat step(200, 200, CV_32F, cv::Scalar(1.2));
  step(cv::Rect(0, 0, 100, 200)).setTo(0.6);
  const cv::Mat r = sense_depth(step, s, 3);
  int holes = 0, flying = 0, edge = 0;
  for (int y = 0; y < r.rows; ++y)
    for (int x = 0; x < r.cols; ++x) {
      const float v = r.at<float>(y, x);
      if (x == 99 || x == 100) {  // a 3x3 neighbourhood spans the step
        ++edge;
        if (v == 0) ++holes;
        if (v > 0.6f && v < 1.2f) ++flying;
      } else {
        EXPECT_EQ(v, step.at<float>(y, x)) << "(" << x << ", " << y << ") is no edge";
      }
    }
  EXPECT_EQ(holes + flying, edge) << "an edge pixel is a hole or between the surfaces";
  EXPECT_NEAR(holes / double(edge), s.edge_hole, 0.08);
  s.edge_jump = 0.7;  // a step of 0.6 m is no edge then
  EXPECT_EQ(cv::norm(sense_depth(step, s, 3), step, cv::NORM_INF), 0.0);
}

// A glass square at 0.6 m before a plane at 1 m, the depth reading through it: the square's
// silhouette is an edge (holes, or flying pixels between the glass and the plane), its inside and
// the plane around read the plane.
TEST(DepthSensor, ASurfaceReadThroughIsAnEdgeAtItsSilhouetteOnly) {
  DepthSensor s;
  s.noise_floor = s.noise_quadratic = s.dropout = 0;
  const cv::Mat through(200, 200, CV_32F, cv::Scalar(1.0));
  cv::Mat glass = through.clone();
  glass(cv::Rect(50, 50, 100, 100)).setTo(0.6);
  const cv::Mat r = sense_depth(through, s, 5, glass);
  int holes = 0, flying = 0, edge = 0;
  for (int y = 0; y < r.rows; ++y)
    for (int x = 0; x < r.cols; ++x) {
      const float v = r.at<float>(y, x);
      const bool in_x = x >= 49 && x <= 150, in_y = y >= 49 && y <= 150;
      const bool on_edge = (in_y && (x == 49 || x == 50 || x == 149 || x == 150)) ||
                           (in_x && (y == 49 || y == 50 || y == 149 || y == 150));
      if (on_edge) {
        ++edge;
        if (v == 0) ++holes;
        if (v > 0.6f && v < 1.0f) ++flying;
      } else {
        EXPECT_EQ(v, 1.0f) << "(" << x << ", " << y << ") is no edge of the glass: the plane behind it";
      }
    }
  EXPECT_EQ(holes + flying, edge) << "a silhouette pixel is a hole or between the glass and the plane";
  EXPECT_NEAR(holes / double(edge), s.edge_hole, 0.08);
  EXPECT_EQ(cv::norm(sense_depth(through, s, 5, through), sense_depth(through, s, 5), cv::NORM_INF), 0.0)
      << "surfaces equal to the depth add no edge";
}

// A time-of-flight camera 0.5 m above a solid glass ball (radius 3 cm) on the table: along the
// ray through the ball's centre (no bend) the light crosses 6 cm of glass at index 1.5, so the
// table reads 3 cm farther than it is; every ray through the ball reads the table farther than
// its 0.5 m (the path to it is no shorter than straight down, and slower in the glass).
TEST(TimeOfFlight, ThroughASolidBallTheTableReadsFartherByTheGlasssExtraPath) {
  Scene scene;
  scene.shape = Shape(ObjectKind::ball, {0.03, 0, 0});
  scene.object_to_world(2, 3) = 0.03;
  View view;
  view.camera = tod::CameraModel{200, 200, 50, 50, 0.12, 101, 101};
  view.world_to_camera.topLeftCorner<3, 3>() = Eigen::Vector3d(1, -1, -1).asDiagonal();  // looking down
  view.world_to_camera(2, 3) = 0.5;
  RenderOptions o;
  o.image = false;
  o.depth = DepthKind::truth;
  const RenderResult truth = render(scene, view, o);
  o.depth = DepthKind::tof;
  const RenderResult tof = render(scene, view, o);
  EXPECT_NEAR(truth.depth.at<float>(50, 50), 0.44, 1e-4) << "the ball's top";
  EXPECT_NEAR(tof.depth.at<float>(50, 50), 0.5 + (scene.ior - 1) * 0.06, 1e-4);
  int through = 0, holes = 0;
  for (int y = 0; y < 101; ++y)
    for (int x = 0; x < 101; ++x) {
      const float t = tof.depth.at<float>(y, x);
      if (!truth.mask.at<uchar>(y, x)) {
        EXPECT_NEAR(t, truth.depth.at<float>(y, x), 1e-6) << "(" << x << ", " << y << ") beside the ball";
      } else if (t == 0) {
        ++holes;
      } else {
        ++through;
        EXPECT_GT(t, 0.5) << "(" << x << ", " << y << ") through the ball";
      }
    }
  EXPECT_GT(through, 4 * holes) << "only grazing rays return nothing";
  EXPECT_GT(holes, 0) << "grazing rays return nothing";
}

TEST(DepthSensor, OutOfRangeAndNothingHitReturnNothingAndASeedIsOneReading) {
  const DepthSensor s;
  cv::Mat z(10, 30, CV_32F, cv::Scalar(1.0));
  z(cv::Rect(0, 0, 10, 10)).setTo(0.1);  // nearer than min_range
  z(cv::Rect(10, 0, 10, 10)).setTo(0);   // nothing hit
  z(cv::Rect(20, 0, 10, 10)).setTo(6);   // farther than max_range
  const cv::Mat r = sense_depth(z, s, 1);
  for (int y = 1; y < 9; ++y)
    for (int x : {1, 2, 3, 4, 5, 6, 7, 8, 11, 15, 18, 21, 25, 28}) EXPECT_EQ(r.at<float>(y, x), 0.0f) << x << "," << y;
  EXPECT_EQ(cv::norm(r, sense_depth(z, s, 1), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(sense_depth(cv::Mat(50, 50, CV_32F, cv::Scalar(1.0)), s, 1),
                     sense_depth(cv::Mat(50, 50, CV_32F, cv::Scalar(1.0)), s, 2), cv::NORM_INF),
            0.0);
}

// A 640x360 scan of 3 frames with its registered depth.
TEST(Synth, RegisteredDepthIsTheOpaqueTwinsAndThroughTheGlassTheBackgrounds) {
  ScanOptions o;
  o.out = fs::temp_directory_path() / "keypose_synth_registered_depth";
  fs::remove_all(o.out);
  o.trajectory.frames = 3;
  o.camera = tod::CameraModel{337.8, 337.8, 319.5, 179.5, 0.12, 640, 360};
  o.depth = false;
  o.click_views = 2;
  o.registered_depth = true;
  make_scan(o);
  EXPECT_EQ(add_registered_depth(o), 0) << "the scan rendered them";
  const tod::Sequence seq = tod::read_sequence(o.out);
  ASSERT_EQ(seq.frames.size(), 3u);
  for (const auto& f : seq.frames) {
    const cv::Mat opaque = tod::read_depth(tod::depth_path(o.out, f.id, tod::DepthSource::opaque), 640, 360);
    const cv::Mat sensor = tod::read_depth(tod::depth_path(o.out, f.id, tod::DepthSource::sensor), 640, 360);
    const cv::Mat mask = cv::imread(f.mask.string(), cv::IMREAD_GRAYSCALE);
    cv::Mat inner, outer;
    cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, {9, 9}));
    cv::dilate(mask, outer, cv::getStructuringElement(cv::MORPH_ELLIPSE, {31, 31}));
    ASSERT_GT(cv::countNonZero(inner), 100) << f.id;
    // On the object: the opaque twin's surface, at the keypoints' depths give or take its size.
    double kz_min = 1e9, kz_max = 0;
    for (const auto& k : f.left.kp_target.keypoints) kz_min = std::min(kz_min, k.z), kz_max = std::max(kz_max, k.z);
    std::vector<float> on_opaque, on_sensor, off;
    for (int y = 0; y < 360; ++y)
      for (int x = 0; x < 640; ++x) {
        const float a = opaque.at<float>(y, x), b = sensor.at<float>(y, x);
        if (inner.at<uchar>(y, x)) {
          if (a > 0) on_opaque.push_back(a);
          if (a > 0 && b > 0) on_sensor.push_back(b - a);
        } else if (!outer.at<uchar>(y, x) && a > 0 && b > 0) {
          off.push_back(std::abs(a - b));
        }
      }
    auto median = [](std::vector<float> v) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    // Just outside the silhouette the sensor's footprint mixes the object with what lies beside
    // it, glass or opaque: as many holes there in either (and more than the speckle's).
    cv::Mat ring;
    cv::dilate(mask, ring, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
    ring -= mask;
    int ring_pixels = 0, opaque_holes = 0, sensor_holes = 0;
    for (int y = 0; y < 360; ++y)
      for (int x = 0; x < 640; ++x)
        if (ring.at<uchar>(y, x)) {
          ++ring_pixels;
          opaque_holes += opaque.at<float>(y, x) == 0;
          sensor_holes += sensor.at<float>(y, x) == 0;
        }
    ASSERT_GT(ring_pixels, 50) << f.id;
    EXPECT_GT(sensor_holes, 0.15 * ring_pixels) << f.id << ": the glass's silhouette is an edge";
    EXPECT_NEAR(sensor_holes / double(ring_pixels), opaque_holes / double(ring_pixels), 0.1) << f.id;
    ASSERT_GT(on_opaque.size(), 0.9 * cv::countNonZero(inner)) << f.id << ": the opaque object returns depth";
    EXPECT_GT(median(on_opaque), kz_min - 0.08) << f.id;
    EXPECT_LT(median(on_opaque), kz_max + 0.08) << f.id;
    ASSERT_GT(on_sensor.size(), 20u) << f.id;
    EXPECT_GT(median(on_sensor), 0.02) << f.id << ": through the glass the sensor sees what lies behind it";
    EXPECT_LT(median(off), 0.01) << f.id << ": away from the object both read the same scene";
  }
  fs::remove(tod::depth_path(o.out, "000002", tod::DepthSource::sensor));
  EXPECT_EQ(add_registered_depth(o), 1) << "a finished scan gains what it lacks";
  EXPECT_TRUE(fs::exists(tod::depth_path(o.out, "000002", tod::DepthSource::sensor)));
  fs::remove_all(o.out);
}

}  // namespace
}  // namespace kp::synth
