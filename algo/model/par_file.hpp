// Camera poses in the Middlebury par.txt layout: first line N, then per image
// "name k11..k33 r11..r33 t1 t2 t3" with x_cam = R x_world + t and P = K [R | t].
#pragma once
#include <string>
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"

namespace magpie::model {

struct ViewPose {
  std::string name;  // image file name, relative to the images folder
  Mat3 K = Mat3::Identity();
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  Vec3 centre() const { return -R.transpose() * t; }
};

// A malformed or truncated file gives Err::corrupt_data with the line number.
Result<std::vector<ViewPose>> read_par(const std::string& path);
Status write_par(const std::string& path, const std::vector<ViewPose>& views);

}  // namespace magpie::model
