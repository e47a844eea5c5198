// AprilTag families from libapriltag by name, owned (created and destroyed with the object).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

struct apriltag_family;

namespace kp {

class TagFamily {
 public:
  explicit TagFamily(const std::string& name);  // throws for a name libapriltag lacks
  ~TagFamily();
  TagFamily(const TagFamily&) = delete;
  TagFamily& operator=(const TagFamily&) = delete;

  apriltag_family* get() const { return family_; }
  const std::string& name() const { return name_; }
  // The tag's printed pattern from the family's code bits: total_width x total_width cells,
  // 0 black / 255 white, the white quiet border included (libapriltag's apriltag_to_image).
  cv::Mat pattern(int id) const;

 private:
  std::string name_;
  apriltag_family* family_ = nullptr;
  void (*destroy_)(apriltag_family*) = nullptr;
};

}  // namespace kp
