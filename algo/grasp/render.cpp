#include "algo/grasp/render.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace magpie::grasp {
namespace {

struct View {
  Mat3 r;  // rows: screen right, screen up, towards the viewer
};

void put(img::Image8& im, int x, int y, const std::uint8_t c[3]) {
  if (x < 0 || y < 0 || x >= im.width || y >= im.height) return;
  std::uint8_t* p = im.row(y) + 3 * x;
  p[0] = c[0], p[1] = c[1], p[2] = c[2];
}

void line(img::Image8& im, double x0, double y0, double x1, double y1, const std::uint8_t c[3]) {
  const int n = static_cast<int>(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    put(im, static_cast<int>(std::lround(x0 + t * (x1 - x0))), static_cast<int>(std::lround(y0 + t * (y1 - y0))), c);
  }
}

}  // namespace

img::Image8 render_plan(const PlanJob& job, const GripperModel& g, int max_grasps, int px) {
  const VoxelModel& m = job.model();
  const View views[3] = {
      {(Mat3() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished()},   // front: looking along +y
      {(Mat3() << 0, 1, 0, 0, 0, 1, 1, 0, 0).finished()},    // side: looking along -x
      {(Mat3() << 1, 0, 0, 0, 1, 0, 0, 0, 1).finished()},    // top: looking down
  };
  img::Image8 im;
  im.width = 3 * px;
  im.height = px;
  im.channels = 3;
  im.pixels.assign(static_cast<std::size_t>(im.width) * im.height * 3, 255);
  const Vec3 centre = 0.5 * (m.lo + m.hi);
  const double extent = std::max(0.12, (m.hi - m.lo).maxCoeff() + 2 * g.finger_length + 0.06);
  const double scale = px / extent;
  std::vector<float> depth(static_cast<std::size_t>(px) * px);
  const std::uint8_t colours[3][3] = {{220, 30, 30}, {30, 150, 30}, {40, 60, 220}};
  const Vec3 light = Vec3(0.3, -0.5, 0.8).normalized();
  for (int vi = 0; vi < 3; ++vi) {
    const Mat3& r = views[vi].r;
    auto project = [&](const Vec3& p, double& sx, double& sy) {
      const Vec3 q = r * (p - centre);
      sx = vi * px + px / 2.0 + q.x() * scale;
      sy = px / 2.0 - q.y() * scale;
      return q.z();
    };
    std::fill(depth.begin(), depth.end(), -1e9f);
    const int half = std::max(1, static_cast<int>(std::lround(0.5 * m.h * scale)));
    for (const Voxel& v : m.voxels) {
      double sx, sy;
      const double d = project(v.p.cast<double>(), sx, sy);
      const double shade = 0.35 + 0.65 * std::max(0.0, v.n.cast<double>().dot(light));
      const std::uint8_t c[3] = {static_cast<std::uint8_t>(200 * shade), static_cast<std::uint8_t>(190 * shade),
                                 static_cast<std::uint8_t>(170 * shade)};
      for (int dy = -half; dy <= half; ++dy)
        for (int dx = -half; dx <= half; ++dx) {
          const int x = static_cast<int>(sx) + dx, y = static_cast<int>(sy) + dy;
          if (x < vi * px || x >= (vi + 1) * px || y < 0 || y >= px) continue;
          float& z = depth[static_cast<std::size_t>(y) * px + (x - vi * px)];
          if (d > z) z = static_cast<float>(d), put(im, x, y, c);
        }
    }
    const auto grasps = job.planner().grasps();
    for (int k = std::min<int>(max_grasps, static_cast<int>(grasps.size())) - 1; k >= 0; --k) {
      const Grasp& gr = grasps[k];
      const HandPose pose{gr.center, gr.closing, gr.approach};
      for (const Box& b : hand_boxes(g, pose, gr.width, 0.0)) {
        Vec3 corner[8];
        for (int i = 0; i < 8; ++i)
          corner[i] = b.centre + b.axes * Vec3((i & 1 ? 1 : -1) * b.half.x(), (i & 2 ? 1 : -1) * b.half.y(),
                                               (i & 4 ? 1 : -1) * b.half.z());
        for (int i = 0; i < 8; ++i)
          for (int bit = 1; bit < 8; bit <<= 1) {
            const int j = i | bit;
            if (j == i) continue;
            double x0, y0, x1, y1;
            project(corner[i], x0, y0);
            project(corner[j], x1, y1);
            line(im, x0, y0, x1, y1, colours[k % 3]);
          }
      }
    }
    const std::uint8_t grey[3] = {160, 160, 160};
    if (vi > 0) line(im, vi * px, 0, vi * px, px - 1, grey);
  }
  return im;
}

}  // namespace magpie::grasp
