#include "algo/model/object_texture.hpp"

#include <algorithm>
#include <cmath>

#include "algo/model/triangulate.hpp"

namespace magpie::model {

ObjectTexture::ObjectTexture(std::span<const pc::OrientedPoint> pts, std::span<const ExpandView> views,
                             const Intrinsics& K, const ObjectTextureParams& p)
    : pts_(pts), views_(views), K_(K), p_(p) {
  every_ = std::max<std::size_t>(1, pts_.size() / std::max<std::size_t>(1, p_.max_points));
  centres_.reserve(views_.size());
  for (const ExpandView& v : views_) centres_.push_back(camera_centre(v.cam));
}

StepState ObjectTexture::step(const Budget& budget) {
  while (next_ < pts_.size()) {
    const std::size_t end = std::min(pts_.size(), next_ + every_ * static_cast<std::size_t>(std::max(1, p_.chunk)));
    for (; next_ < end; next_ += every_) look(pts_[next_]);
    if (budget.expired()) break;
  }
  return next_ < pts_.size() ? StepState::running : StepState::done;
}

void ObjectTexture::look(const pc::OrientedPoint& q) {
  const Vec3 X(q.x, q.y, q.z), n = Vec3(q.nx, q.ny, q.nz).normalized();
  if (!n.allFinite()) return;
  // The most frontal view that has the window (and its gradients) inside its image.
  const int h = p_.half_window, W = 2 * h + 1;
  int best = -1, bx = 0, by = 0;
  double best_cos = std::cos(p_.max_view_deg * M_PI / 180);
  for (std::size_t v = 0; v < views_.size(); ++v) {
    const double c = n.dot((centres_[v] - X).normalized());
    if (c <= best_cos) continue;
    Vec2 uv;
    if (!project(K_, views_[v].cam.R, views_[v].cam.t, X, uv)) continue;
    const cv::Mat& g = views_[v].frame.gray;
    const int x = static_cast<int>(std::lround(uv.x())), y = static_cast<int>(std::lround(uv.y()));
    if (x <= h || y <= h || x >= g.cols - h - 1 || y >= g.rows - h - 1) continue;
    best = static_cast<int>(v), best_cos = c, bx = x, by = y;
  }
  if (best < 0) return;
  const cv::Mat& g = views_[static_cast<std::size_t>(best)].frame.gray;
  double xx = 0, xy = 0, yy = 0;
  for (int dy = -h; dy <= h; ++dy) {
    const std::uint8_t* up = g.ptr<std::uint8_t>(by + dy - 1);
    const std::uint8_t* row = g.ptr<std::uint8_t>(by + dy);
    const std::uint8_t* down = g.ptr<std::uint8_t>(by + dy + 1);
    for (int dx = -h; dx <= h; ++dx) {
      const double gx = 0.5 * (row[bx + dx + 1] - row[bx + dx - 1]), gy = 0.5 * (down[bx + dx] - up[bx + dx]);
      xx += gx * gx, xy += gx * gy, yy += gy * gy;
    }
  }
  const double N = W * W;
  xx /= N, xy /= N, yy /= N;
  const double lmin = 0.5 * (xx + yy) - std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
  ++st_.samples;
  st_.textured += lmin >= p_.min_gradient * p_.min_gradient;
}

}  // namespace magpie::model
