// Per-frame features: sub-pixel corner positions, the KLT chain each belongs to, and a
// descriptor used to re-find the same corner across wide baselines and loop closures: ORB
// (32 bytes, binary) on KLT corners for streams and dense rings, or RootSIFT (128 bytes,
// quantized) on SIFT keypoints for small unordered sets whose views are far apart.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <vector>

#include <opencv2/core.hpp>

namespace magpie::model {

constexpr int kDescBytes = 32;   // ORB
constexpr int kSiftBytes = 128;  // RootSIFT, one byte per component

enum class Descriptor : std::uint8_t { orb, rootsift };

struct FrameFeatures {
  explicit FrameFeatures(std::pmr::memory_resource* mr = std::pmr::get_default_resource())
      : px(mr), chain(mr), desc(mr), has_desc(mr) {}
  std::pmr::vector<cv::Point2f> px;     // pixel position (origin top-left)
  std::pmr::vector<std::int32_t> chain; // KLT chain id: same id in consecutive frames = tracked
  std::pmr::vector<std::uint8_t> desc;  // kDescBytes (orb) or kSiftBytes (rootsift) per feature
  std::pmr::vector<std::uint8_t> has_desc;  // 0 near the border where ORB cannot describe
  Descriptor kind = Descriptor::orb;
  int size() const { return static_cast<int>(px.size()); }
};

// Intrinsics shared by the pipeline (pinhole, no distortion: the Middlebury par files and the
// emulator's camera have none).
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

}  // namespace magpie::model
