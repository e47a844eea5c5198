// Augmentations keep labels on the image content: dots rendered at the keypoints (left at u, right
// at u - d) are found after augmentation where the updated labels say; rotation keeps rows equal
// in left and right; mirroring round-trips, and a mirrored evaluation crop maps back; photometric
// changes leave labels alone; a seed always gives the same sample.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <set>
#include <tuple>

#include "keypose/data/sample.h"

namespace kp::tod {
namespace {

// A 756x424 model-camera frame: textured noise with a bright dot per keypoint in both images.
ModelFrame dot_frame() {
  ModelFrame f;
  f.source = "synthetic/dots/000000";
  f.left_view.camera = {400, 400, 371.3, 209.7, 0.12, 756, 424};
  f.left_view.world_to_camera = Eigen::Matrix4d::Identity();
  f.left_view.world_to_camera.topRightCorner<3, 1>() = Eigen::Vector3d(0.02, -0.01, 0.05);
  f.left_view.keypoints = {{402.3, 221.6, 0.71, true}, {431.7, 262.2, 0.76, true}};
  cv::RNG rng(5);
  for (cv::Mat* m : {&f.left, &f.right}) {
    *m = cv::Mat(424, 756, CV_8UC3);
    rng.fill(*m, cv::RNG::UNIFORM, 20, 60);
  }
  for (const auto& k : f.left_view.keypoints) {
    const double d = f.left_view.camera.disparity(k.z);
    for (auto [img, u] : {std::pair{&f.left, k.u}, std::pair{&f.right, k.u - d}})
      cv::circle(*img, cv::Point(static_cast<int>(u * 256), static_cast<int>(k.v * 256)), 4 * 256, cv::Scalar::all(255),
                 cv::FILLED, cv::LINE_AA, 8);
  }
  // A second frame for the projection targets: the same world points seen from elsewhere.
  View other = f.left_view;
  other.world_to_camera.topRightCorner<3, 1>() += Eigen::Vector3d(0.1, 0, 0);
  for (std::size_t i = 0; i < other.keypoints.size(); ++i) {
    const Eigen::Vector3d c = apply(other.world_to_camera, f.left_view.world_point(i));
    const Eigen::Vector3d uvd = other.camera.xyz_to_uvd(c);
    other.keypoints[i] = {uvd.x(), uvd.y(), c.z(), true};
  }
  f.proj = {other};
  return f;
}

// The brightness centroid of the dot nearest to `near` in a crop.
cv::Point2d find_dot(const cv::Mat& crop, cv::Point2d near) {
  cv::Mat gray;
  cv::cvtColor(crop, gray, cv::COLOR_BGR2GRAY);
  double sx = 0, sy = 0, sw = 0;
  for (int y = std::max(0, static_cast<int>(near.y) - 12); y < std::min(gray.rows, static_cast<int>(near.y) + 13); ++y)
    for (int x = std::max(0, static_cast<int>(near.x) - 12); x < std::min(gray.cols, static_cast<int>(near.x) + 13);
         ++x) {
      const double w = std::max(0, gray.at<uchar>(y, x) - 90);
      sx += w * x;
      sy += w * y;
      sw += w;
    }
  return sw > 0 ? cv::Point2d(sx / sw, sy / sw) : cv::Point2d(-1e9, -1e9);
}

AugmentConfig geometric_only(double rot, bool mirror) {
  AugmentConfig a;
  a.rot_x_deg = rot;
  a.mirror = mirror;
  a.occ_fraction = 0;
  a.gamma_min = a.gamma_max = 1;
  a.noise = 0;
  a.blur_min = a.blur_max = 0;
  a.hue = 0;
  a.saturation_min = a.saturation_max = 1;
  a.contrast_min = a.contrast_max = 1;
  a.brightness = 0;
  return a;
}

void expect_dots_at_labels(const Sample& s) {
  for (std::size_t i = 0; i < s.targets.uvd.size(); ++i) {
    const auto& t = s.targets.uvd[i];
    const cv::Point2d left(t.x(), t.y());
    const cv::Point2d right(t.x() + s.crop.left_x - s.crop.right_x - t.z(), t.y());  // u - d in right-crop px
    const cv::Point2d fl = find_dot(s.left, left), fr = find_dot(s.right, right);
    EXPECT_NEAR(fl.x, left.x, 0.35) << s.source << " kp " << i;
    EXPECT_NEAR(fl.y, left.y, 0.35);
    EXPECT_NEAR(fr.x, right.x, 0.35);
    EXPECT_NEAR(fr.y, right.y, 0.35);
    EXPECT_NEAR(fl.y, fr.y, 0.35) << "rows must stay epipolar";
  }
}

TEST(Augment, UnaugmentedCropsHoldTheDotsAtTheLabels) {
  const ModelFrame f = dot_frame();
  const auto r = make_eval_sample(f, {});
  ASSERT_TRUE(r.sample) << r.dropped;
  expect_dots_at_labels(*r.sample);
}

TEST(Augment, RotationMovesLabelsWithTheImagesAndKeepsRowsEpipolar) {
  const ModelFrame f = dot_frame();
  int rotated = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const auto r = make_training_sample(f, geometric_only(5, false), {}, seed);
    ASSERT_TRUE(r.sample) << r.dropped;
    expect_dots_at_labels(*r.sample);
    // The world does not move: crop UVD -> world is the same point.
    const auto& t = r.sample->targets;
    const Eigen::Vector4d c = t.crop_to_camera * t.uvd[1].homogeneous();
    EXPECT_LT((apply(t.to_world, c.head<3>() / c.w()) - f.left_view.world_point(1)).norm(), 1e-9);
    rotated += std::abs(r.sample->left_view.keypoints[0].v - f.left_view.keypoints[0].v) > 1.0;
  }
  EXPECT_GE(rotated, 6) << "the rotations drawn should move the keypoints";
}

// Crops away from the object (negative_crops): about their share of the samples, each inside
// the image with no dot (no keypoint) in it and every keypoint marked invisible; the others hold
// the dots at their labels.
TEST(Augment, NegativeCropsHoldNoKeypointAndAreMarkedSo) {
  const ModelFrame f = dot_frame();
  AugmentConfig a = geometric_only(5, true);
  a.negative_crops = 0.5;
  int negatives = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const auto r = make_training_sample(f, a, {}, seed);
    ASSERT_TRUE(r.sample) << r.dropped;
    const Sample& s = *r.sample;
    if (!s.negative) {
      expect_dots_at_labels(s);
      continue;
    }
    ++negatives;
    for (std::size_t i = 0; i < s.targets.uvd.size(); ++i) {
      EXPECT_EQ(s.targets.visible[i], 0.0f);
      const auto& t = s.targets.uvd[i];
      EXPECT_TRUE(t.x() < -4 || t.x() > s.crop.width + 4 || t.y() < -4 || t.y() > s.crop.height + 4)
          << "seed " << seed << ": keypoint " << i << " at " << t.transpose() << " inside the crop";
    }
    for (const auto& v : s.targets.proj_visible)
      for (float x : v) EXPECT_EQ(x, 0.0f);
    double top = 0;
    cv::Mat gray;
    cv::cvtColor(s.left, gray, cv::COLOR_BGR2GRAY);
    cv::minMaxLoc(gray, nullptr, &top);
    EXPECT_LT(top, 120) << "seed " << seed << ": a dot in a crop away from the object";
    EXPECT_TRUE(crop_problem(s.crop, f.left.cols, f.left.rows, CropSpec{}.margin).empty());
  }
  EXPECT_GE(negatives, 12);
  EXPECT_LE(negatives, 28);
}

// With the frame's object-free twin, about half of the negative crops are the twin's at the
// object's own place (its pixels, the left twin for the left crop unless mirrored, every keypoint
// invisible), the rest away from the object in the frame itself, as without a twin.
TEST(Augment, NegativeCropsTakeTheTwinAtTheObjectsPlace) {
  ModelFrame f = dot_frame();
  AugmentConfig a = geometric_only(0, true);
  a.negative_crops = 0.9;
  a.dither = 5;
  const auto centred = make_eval_sample(f, {});
  const auto mirrored = make_eval_sample(f, {}, true);
  ASSERT_TRUE(centred.sample && mirrored.sample);
  f.free_left = cv::Mat(f.left.size(), CV_8UC3, cv::Scalar::all(140));
  f.free_right = cv::Mat(f.left.size(), CV_8UC3, cv::Scalar::all(170));
  int twins = 0, away = 0, swapped = 0;
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    const auto r = make_training_sample(f, a, {}, seed);
    ASSERT_TRUE(r.sample) << r.dropped;
    const Sample& s = *r.sample;
    if (!s.negative) continue;
    for (float v : s.targets.visible) EXPECT_EQ(v, 0.0f);
    for (const auto& v : s.targets.proj_visible)
      for (float x : v) EXPECT_EQ(x, 0.0f);
    if (!s.twin) {
      ++away;
      EXPECT_LT(cv::mean(s.left)[0], 100) << "seed " << seed << ": an away crop is the frame's own";
      continue;
    }
    ++twins;
    swapped += s.mirrored;
    const CropWindow& at = (s.mirrored ? mirrored : centred).sample->crop;
    EXPECT_LE(std::abs(s.crop.left_x - at.left_x), 6) << "seed " << seed << ": at the object's place";
    EXPECT_LE(std::abs(s.crop.top - at.top), 6) << "seed " << seed;
    EXPECT_NEAR(cv::mean(s.left)[0], s.mirrored ? 170 : 140, 0.5) << "seed " << seed;
    EXPECT_NEAR(cv::mean(s.right)[0], s.mirrored ? 140 : 170, 0.5) << "seed " << seed;
  }
  EXPECT_GE(twins, 15);
  EXPECT_GE(away, 15);
  EXPECT_GE(swapped, 3) << "mirroring swaps the twin's images too";
  EXPECT_LT(swapped, twins);
  f.free_left.release();
  f.free_right.release();
  for (std::uint64_t seed = 1; seed <= 20; ++seed) EXPECT_FALSE(make_training_sample(f, a, {}, seed).sample->twin);
}

// The mask's weighted centroid within 12 px of `near` in a crop's mask (CV_32F).
cv::Point2d mask_centroid(const cv::Mat& mask, cv::Point2d near) {
  double sx = 0, sy = 0, sw = 0;
  for (int y = std::max(0, static_cast<int>(near.y) - 12); y < std::min(mask.rows, static_cast<int>(near.y) + 13); ++y)
    for (int x = std::max(0, static_cast<int>(near.x) - 12); x < std::min(mask.cols, static_cast<int>(near.x) + 13);
         ++x) {
      const double w = mask.at<float>(y, x);
      sx += w * x, sy += w * y, sw += w;
    }
  return sw > 0 ? cv::Point2d(sx / sw, sy / sw) : cv::Point2d(-1e9, -1e9);
}

// The finder's mask target (find_target: mask) lies on the object's pixels of the left crop
// through rotation and mirroring: the dots' mask (drawn where the left image has them) is found
// where the crop shows the dots; mirrored, the left crop is the right image's, whose mask is the
// left one moved by the keypoints' mean disparity (off by each dot's difference from that mean).
// Under the occluder, in a twin's crop and without a mask: no target.
TEST(Augment, TheMaskTargetLiesOnTheObjectsPixels) {
  ModelFrame f = dot_frame();
  f.mask = cv::Mat::zeros(f.left.size(), CV_8U);
  double mean_d = 0;
  for (const auto& k : f.left_view.keypoints) {
    cv::circle(f.mask, cv::Point(static_cast<int>(k.u * 256), static_cast<int>(k.v * 256)), 4 * 256, cv::Scalar(255),
               cv::FILLED, cv::LINE_AA, 8);
    mean_d += f.left_view.camera.disparity(k.z) / 2;
  }
  const double whole = cv::sum(f.mask)[0] / 255;  // the dots' area
  int mirrored = 0, occluded = 0;
  for (std::uint64_t seed = 1; seed <= 16; ++seed) {
    AugmentConfig a = geometric_only(5, true);
    a.occ_fraction = seed > 8 ? 0.3 : 0;
    const auto r = make_training_sample(f, a, {}, seed);
    ASSERT_TRUE(r.sample) << r.dropped;
    const Sample& s = *r.sample;
    ASSERT_EQ(s.mask.type(), CV_32F);
    ASSERT_EQ(s.mask.size(), s.left.size());
    mirrored += s.mirrored;
    cv::Mat grey;  // the occluder's pixels (photometric paints them 0.5)
    cv::inRange(s.left, cv::Scalar::all(128), cv::Scalar::all(128), grey);
    if (cv::countNonZero(grey) > 20) {
      ++occluded;
      cv::Mat covered;
      cv::compare(s.mask, 0, covered, cv::CMP_GT);
      EXPECT_EQ(cv::countNonZero(covered & grey), 0) << "seed " << seed << ": a target under the occluder";
      continue;
    }
    for (std::size_t i = 0; i < s.targets.uvd.size(); ++i) {
      const cv::Point2d at(s.targets.uvd[i].x(), s.targets.uvd[i].y());
      const cv::Point2d dot = find_dot(s.left, at), m = mask_centroid(s.mask, at);
      const double off = s.mirrored ? std::abs(f.left_view.camera.disparity(f.left_view.keypoints[i].z) - mean_d) : 0;
      EXPECT_NEAR(m.x, dot.x, off + 0.35) << "seed " << seed << " kp " << i << (s.mirrored ? " (mirrored)" : "");
      EXPECT_NEAR(m.y, dot.y, 0.35) << "seed " << seed << " kp " << i;
    }
    EXPECT_NEAR(cv::sum(s.mask)[0], whole, 0.03 * whole) << "seed " << seed << ": both dots, whole";
  }
  EXPECT_GE(mirrored, 2);
  EXPECT_LE(mirrored, 14);
  EXPECT_GE(occluded, 2);

  f.free_left = cv::Mat(f.left.size(), CV_8UC3, cv::Scalar::all(140));
  f.free_right = f.free_left.clone();
  AugmentConfig a = geometric_only(0, false);
  a.negative_crops = 0.9;
  int twins = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Sample s = *make_training_sample(f, a, {}, seed).sample;
    if (!s.twin) continue;
    ++twins;
    EXPECT_EQ(cv::countNonZero(s.mask), 0) << "seed " << seed << ": the twin has no object";
  }
  EXPECT_GE(twins, 3);
  f.mask.release();
  EXPECT_TRUE(make_training_sample(f, a, {}, 1).sample->mask.empty());
}

TEST(Augment, MirroringSwapsAndFlipsConsistently) {
  const ModelFrame f = dot_frame();
  int mirrored = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const auto r = make_training_sample(f, geometric_only(5, true), {}, seed);
    ASSERT_TRUE(r.sample) << r.dropped;
    expect_dots_at_labels(*r.sample);
    mirrored += r.sample->mirrored;
    // The projection into the other view still lands on its labels.
    const auto& t = r.sample->targets;
    for (std::size_t k = 0; k < 2; ++k) {
      const Eigen::Vector4d c = t.crop_to_camera * t.uvd[k].homogeneous();
      const Eigen::Vector4d p = t.proj[0] * apply(t.to_world, c.head<3>() / c.w()).homogeneous();
      EXPECT_NEAR(p.x() / p.w(), t.proj_uv[0][k].x(), 1e-6);
      EXPECT_NEAR(p.y() / p.w(), t.proj_uv[0][k].y(), 1e-6);
    }
  }
  EXPECT_GE(mirrored, 2);
  EXPECT_LE(mirrored, 8);
}

TEST(Augment, MirroringTwiceIsTheIdentity) {
  const ModelFrame f = dot_frame();
  const View once = mirror_view(f.left_view, 756);
  const View twice = mirror_view(once, 756);
  EXPECT_LT((twice.world_to_camera - f.left_view.world_to_camera).norm(), 1e-12);
  EXPECT_NEAR(twice.camera.cx, f.left_view.camera.cx, 1e-12);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(twice.keypoints[i].u, f.left_view.keypoints[i].u, 1e-9);
    EXPECT_LT((once.world_point(i) - f.left_view.world_point(i)).norm(), 1e-9) << "mirroring keeps the world";
  }
  const GeometricWarp g = augment_geometry(const_cast<View&>(once), false, 0, 756);
  EXPECT_FALSE(g.swapped);
  cv::Mat a = warp_crop(f.right, Eigen::Matrix3d{{-1, 0, 755}, {0, 1, 0}, {0, 0, 1}}, 0, 0, 756, 424);
  cv::Mat b = warp_crop(a, Eigen::Matrix3d{{-1, 0, 755}, {0, 1, 0}, {0, 0, 1}}, 0, 0, 756, 424);
  EXPECT_EQ(cv::norm(b, f.right, cv::NORM_INF), 0.0);
}

// Test-time mirroring's crop: the dots sit at its labels, and mirror_uvd takes each label back to
// the plain crop's label in the unmirrored image.
TEST(Augment, AMirroredEvalCropHoldsTheDotsAndItsLabelsMapBack) {
  const ModelFrame f = dot_frame();
  const auto plain = make_eval_sample(f, {});
  const auto mirrored = make_eval_sample(f, {}, true);
  ASSERT_TRUE(plain.sample && mirrored.sample) << plain.dropped << mirrored.dropped;
  const Sample& m = *mirrored.sample;
  EXPECT_TRUE(m.mirrored);
  expect_dots_at_labels(m);
  for (std::size_t i = 0; i < 2; ++i) {
    const Eigen::Vector3d at(m.crop.left_x, m.crop.top, 0),
        plain_at(plain.sample->crop.left_x, plain.sample->crop.top, 0);
    const Eigen::Vector3d back = mirror_uvd(m.targets.uvd[i] + at, 756);
    EXPECT_LT((back - (plain.sample->targets.uvd[i] + plain_at)).norm(), 1e-9) << "kp " << i;
    EXPECT_GT(std::abs(m.targets.uvd[i].x() - plain.sample->targets.uvd[i].x()), 1.0) << "the crop is mirrored";
  }
}

TEST(Augment, PhotometricChangesPixelsNotLabels) {
  const ModelFrame f = dot_frame();
  const auto plain = make_eval_sample(f, {});
  AugmentConfig a = geometric_only(0, false);
  a.dither = 0;
  a.gamma_min = 0.8;
  a.gamma_max = 1.2;
  a.noise = 4;
  a.hue = 0.1;
  a.saturation_min = 0.6;
  a.saturation_max = 1.2;
  a.contrast_min = 0.7;
  a.contrast_max = 1.2;
  a.brightness = 32;
  a.blur_min = 1;
  a.blur_max = 2;
  const auto r = make_training_sample(f, a, {}, 7);
  ASSERT_TRUE(r.sample);
  EXPECT_EQ(r.sample->crop.left_x, plain.sample->crop.left_x);
  for (std::size_t i = 0; i < 2; ++i)
    EXPECT_LT((r.sample->targets.uvd[i] - plain.sample->targets.uvd[i]).norm(), 1e-12);
  EXPECT_GT(cv::norm(r.sample->left, plain.sample->left, cv::NORM_L1), 0.0);
  // The dots stay where they were (blur and noise blur the centroid only a little).
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& t = plain.sample->targets.uvd[i];
    const cv::Point2d p = find_dot(r.sample->left, {t.x(), t.y()});
    EXPECT_NEAR(p.x, t.x(), 0.6);
    EXPECT_NEAR(p.y, t.y(), 0.6);
  }
}

TEST(Augment, OcclusionCoversTheSamePixelsInBothCrops) {
  ModelFrame f = dot_frame();
  AugmentConfig a = geometric_only(0, false);
  a.occ_fraction = 0.2;
  int seen = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const auto r = make_training_sample(f, a, {}, seed);
    ASSERT_TRUE(r.sample);
    cv::Mat gl, gr;
    cv::inRange(r.sample->left, cv::Scalar::all(128), cv::Scalar::all(128), gl);
    cv::inRange(r.sample->right, cv::Scalar::all(128), cv::Scalar::all(128), gr);
    if (cv::countNonZero(gl) == 0) continue;
    ++seen;
    EXPECT_EQ(cv::countNonZero(gl != gr), 0) << "seed " << seed;
    EXPECT_LE(cv::countNonZero(gl), 0.2 * 180 * 120 + 50);
  }
  EXPECT_GE(seen, 2);
}

TEST(Augment, GammaFollowsItsFormula) {
  cv::Mat left(4, 4, CV_8UC3, cv::Scalar::all(100)), right = left.clone();
  Augmentation a;
  a.left.gamma = 1.2;
  a.right.gamma = 0.8;
  photometric(left, right, a);
  EXPECT_EQ(left.at<cv::Vec3b>(0, 0)[0], cv::saturate_cast<uchar>(255 * std::pow(100 / 255.0, 1.2)));
  EXPECT_EQ(right.at<cv::Vec3b>(0, 0)[0], cv::saturate_cast<uchar>(255 * std::pow(100 / 255.0, 0.8)));
}

// The reference draws gamma, noise, blur and the colour changes separately for the two images,
// blurs always (sigma in the blur range) and takes the noise sd from U(0, noise) / 2.
TEST(Augment, EachImageGetsItsOwnDrawsInTheReferenceRanges) {
  const AugmentConfig c;  // the reference defaults
  int differ = 0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    std::mt19937_64 rng(seed);
    const Augmentation a = draw_augmentation(c, {}, rng);
    EXPECT_TRUE(a.occlude) << "the reference occludes every training sample";
    for (const ImageJitter* j : {&a.left, &a.right}) {
      EXPECT_GE(j->blur, c.blur_min);
      EXPECT_LE(j->blur, c.blur_max);
      EXPECT_GE(j->noise, 0);
      EXPECT_LE(j->noise, c.noise / 2);
      EXPECT_GE(j->gamma, c.gamma_min);
      EXPECT_LE(j->gamma, c.gamma_max);
      EXPECT_LE(std::abs(j->hue), c.hue);
      EXPECT_LE(std::abs(j->brightness), c.brightness);
    }
    differ += a.left.gamma != a.right.gamma && a.left.blur != a.right.blur && a.left.contrast != a.right.contrast;
    // Semi-axes U(1, 2 sqrt(area / pi) occ_fraction).
    const double reach = 2 * std::sqrt(180 * 120 / M_PI) * c.occ_fraction;
    EXPECT_LE(std::max(a.ellipse.size.width, a.ellipse.size.height), 2 * reach + 1e-3);
    EXPECT_GE(std::min(a.ellipse.size.width, a.ellipse.size.height), 2 - 1e-3);
  }
  EXPECT_EQ(differ, 50);
}

// The occluder is painted before blur and noise, as in the reference: its rim is blurred into
// the image around it.
TEST(Augment, TheOccluderIsBlurredWithTheImage) {
  cv::Mat left(60, 60, CV_8UC3, cv::Scalar::all(20)), right = left.clone();
  Augmentation a;
  a.occlude = true;
  a.ellipse = cv::RotatedRect(cv::Point2f(30, 30), cv::Size2f(30, 30), 0);
  a.left.blur = a.right.blur = 2.0;
  photometric(left, right, a);
  EXPECT_NEAR(left.at<cv::Vec3b>(30, 30)[0], 128, 1);
  const int rim = left.at<cv::Vec3b>(30, 45)[0];  // on the edge: between the two levels
  EXPECT_GT(rim, 40);
  EXPECT_LT(rim, 110);
  EXPECT_EQ(cv::norm(left, right, cv::NORM_INF), 0.0);
}

TEST(Augment, ASeedAlwaysGivesTheSameSample) {
  const ModelFrame f = dot_frame();
  const AugmentConfig a;  // every augmentation of the reference defaults
  const auto r1 = make_training_sample(f, a, {}, 42), r2 = make_training_sample(f, a, {}, 42),
             r3 = make_training_sample(f, a, {}, 43);
  ASSERT_TRUE(r1.sample && r2.sample && r3.sample);
  EXPECT_EQ(cv::norm(r1.sample->left, r2.sample->left, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(r1.sample->right, r2.sample->right, cv::NORM_INF), 0.0);
  EXPECT_EQ(r1.sample->crop.left_x, r2.sample->crop.left_x);
  EXPECT_GT(cv::norm(r1.sample->left, r3.sample->left, cv::NORM_L1), 0.0);
}

// The depth points of a crop: a depth image of the dot frame (a plane at 0.9 m, a disc of each
// keypoint's depth under its dot) gives, after rotation and mirroring, points in the sample's
// left camera that lie at its keypoints' camera points where the left crop shows the dots.
TEST(Augment, DepthPointsLieWhereTheCropShowsThem) {
  ModelFrame f = dot_frame();
  f.depth = cv::Mat(424, 756, CV_32F, cv::Scalar(0.9));
  for (const auto& k : f.left_view.keypoints)
    cv::circle(f.depth, cv::Point(static_cast<int>(std::lround(k.u)), static_cast<int>(std::lround(k.v))), 4,
               cv::Scalar(k.z), cv::FILLED);
  constexpr int kPoints = 6000;
  int mirrored = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const auto r = make_training_sample(f, geometric_only(5, true), {}, seed, kPoints);
    ASSERT_TRUE(r.sample) << r.dropped;
    const Sample& s = *r.sample;
    mirrored += s.mirrored;
    ASSERT_EQ(s.points.size(), static_cast<std::size_t>(kPoints));
    ASSERT_EQ(s.point_pixels.size(), static_cast<std::size_t>(kPoints));
    std::set<std::tuple<float, float, float>> distinct;
    for (const auto& p : s.points) distinct.insert({p.x(), p.y(), p.z()});
    EXPECT_EQ(distinct.size(), static_cast<std::size_t>(kPoints)) << "the crop holds thousands: no repeats";
    for (int px : s.point_pixels) ASSERT_TRUE(px >= 0 && px < s.crop.width * s.crop.height) << px;
    for (std::size_t i = 0; i < s.left_view.keypoints.size(); ++i) {
      const Eigen::Vector3d kp = s.left_view.camera_point(i);
      double su = 0, sv = 0;
      int n = 0;
      // Every point of the keypoint's disc (the plane lies 14 cm or more behind it), and only those.
      for (std::size_t j = 0; j < s.points.size(); ++j) {
        if ((s.points[j].cast<double>() - kp).norm() > 0.01) continue;
        su += s.point_pixels[j] % s.crop.width;
        sv += s.point_pixels[j] / s.crop.width;
        ++n;
      }
      // The disc covers about 50 of the crop's 21600 pixels: a dozen of the 6000 points.
      ASSERT_GT(n, 0) << "seed " << seed << " kp " << i << ": no point on the keypoint's disc";
      const cv::Point2d dot = find_dot(s.left, {s.targets.uvd[i].x(), s.targets.uvd[i].y()});
      EXPECT_NEAR(su / n, dot.x, 2.5) << "seed " << seed << " kp " << i << (s.mirrored ? " mirrored" : "");
      EXPECT_NEAR(sv / n, dot.y, 2.5) << "seed " << seed << " kp " << i << (s.mirrored ? " mirrored" : "");
    }
  }
  EXPECT_GT(mirrored, 2);
  EXPECT_LT(mirrored, 10);
  // Evaluation draws the same points every time; a crop without depth is no sample.
  const auto a = make_eval_sample(f, {}, false, kPoints), b = make_eval_sample(f, {}, false, kPoints);
  EXPECT_EQ(a.sample->point_pixels, b.sample->point_pixels);
  f.depth.setTo(0);
  const auto none = make_eval_sample(f, {}, false, kPoints);
  EXPECT_FALSE(none.sample);
  EXPECT_NE(none.dropped.find("no depth in the crop"), std::string::npos) << none.dropped;
  EXPECT_FALSE(make_training_sample(f, geometric_only(5, true), {}, 1, kPoints).sample);
  // Fewer depth pixels than points: each repeated in turn.
  f.depth.at<float>(static_cast<int>(f.left_view.keypoints[0].v), static_cast<int>(f.left_view.keypoints[0].u)) = 0.7f;
  const auto one = make_eval_sample(f, {}, false, kPoints);
  EXPECT_EQ(std::set<int>(one.sample->point_pixels.begin(), one.sample->point_pixels.end()).size(), 1u);
  EXPECT_NEAR(one.sample->points[17].z(), 0.7f, 1e-6);
}

}  // namespace
}  // namespace kp::tod
