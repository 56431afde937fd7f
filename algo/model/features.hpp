// Per-frame features: sub-pixel corner positions, the KLT chain each belongs to, and an ORB
// descriptor (32 bytes) used to re-find the same corner across wide baselines and loop closures.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <vector>

#include <opencv2/core.hpp>

namespace magpie::model {

constexpr int kDescBytes = 32;

struct FrameFeatures {
  explicit FrameFeatures(std::pmr::memory_resource* mr = std::pmr::get_default_resource())
      : px(mr), chain(mr), desc(mr), has_desc(mr) {}
  std::pmr::vector<cv::Point2f> px;     // pixel position (origin top-left)
  std::pmr::vector<std::int32_t> chain; // KLT chain id: same id in consecutive frames = tracked
  std::pmr::vector<std::uint8_t> desc;  // kDescBytes per feature
  std::pmr::vector<std::uint8_t> has_desc;  // 0 near the border where ORB cannot describe
  int size() const { return static_cast<int>(px.size()); }
};

// Intrinsics shared by the pipeline (pinhole, no distortion: the Middlebury par files and the
// emulator's camera have none).
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

}  // namespace magpie::model
