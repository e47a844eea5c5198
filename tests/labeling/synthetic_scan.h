// The labeling suites' shared scan: one clean synthetic scan (no sensor noise, 1 px click noise),
// rendered once per test binary, its truth, and its detected poses.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "labeling/detect.h"
#include "labeling/scan_input.h"
#include "synth/scan.h"
#include "tags/board.h"

namespace kp::label {

namespace fs = std::filesystem;

inline Eigen::Matrix4d matrix(const nlohmann::json& v) {
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = v.at(static_cast<std::size_t>(i)).get<double>();
  return m;
}

// A clean synthetic scan (no sensor noise, 1 px click noise) and its truth.
class Synthetic : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / "keypose_label_scan";
    fs::remove_all(dir_);
    synth::ScanOptions o;
    o.out = dir_;
    o.object = "mug";
    o.texture = "fabric";
    o.trajectory.frames = 24;
    o.noise = 0;
    o.click_noise = 1.0;
    o.seed = 5;
    synth::make_scan(o);
    std::ifstream in(dir_ / "truth.json");
    truth_ = new nlohmann::json(nlohmann::json::parse(in));
    scan_ = new ScanInput(read_scan(dir_));
    board_ = new Board(read_board(dir_ / "board.yaml"));
    poses_ = new DetectReport(detect_scan(*scan_, *board_, {}));
  }
  static void TearDownTestSuite() {
    delete truth_;
    delete scan_;
    delete board_;
    delete poses_;
    fs::remove_all(dir_);
  }
  static std::vector<Eigen::Vector3d> true_keypoints() {
    std::vector<Eigen::Vector3d> k;
    for (const auto& p : (*truth_)["keypoints_world"])
      k.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    return k;
  }
  static inline fs::path dir_;
  static inline nlohmann::json* truth_ = nullptr;
  static inline ScanInput* scan_ = nullptr;
  static inline Board* board_ = nullptr;
  static inline DetectReport* poses_ = nullptr;
};

}  // namespace kp::label
