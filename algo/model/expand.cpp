#include "algo/model/expand.hpp"

#include <algorithm>
#include <cmath>

#include "algo/model/triangulate.hpp"

namespace magpie::model {
namespace {

constexpr double kMarginM = 0.03;          // the grid reaches this far beyond the points
constexpr std::size_t kMaxCells = 1u << 27; // 16 MiB of bits at most

// NCC of two windows of n samples; -1 when either is flat.
double ncc(const float* a, const float* b, int n) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (int k = 0; k < n; ++k) {
    sa += a[k], sb += b[k];
    saa += double(a[k]) * a[k], sbb += double(b[k]) * b[k], sab += double(a[k]) * b[k];
  }
  const double va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  if (va <= 1e-9 || vb <= 1e-9) return -1;
  return (sab - sa * sb / n) / std::sqrt(va * vb);
}

// A (2h+1)^2 window's least-squares plane over its pixel offsets (mean + gx dx + gy dy) and
// the spread left about it.
struct WindowFit {
  double mean = 0, gx = 0, gy = 0;
  double res_var = 0;  // per sample, about the plane
};

WindowFit fit_window(const float* a, int h) {
  const int W = 2 * h + 1, n = W * W;
  double s = 0, s2 = 0, sx = 0, sy = 0;
  for (int dy = -h, k = 0; dy <= h; ++dy)
    for (int dx = -h; dx <= h; ++dx, ++k) {
      const double v = a[k];
      s += v, s2 += v * v, sx += v * dx, sy += v * dy;
    }
  const double sdd = W * h * (h + 1) * (2 * h + 1) / 3.0;  // sum of dx^2 over the window
  WindowFit f;
  f.mean = s / n;
  f.gx = sx / sdd, f.gy = sy / sdd;
  f.res_var = std::max(0.0, (s2 - s * f.mean - f.gx * sx - f.gy * sy) / n);
  return f;
}

// NCC of two windows' residuals about their planes (a shading ramp correlates with any shift of
// itself along the ramp, so it says nothing of the depth); -1 when either is flat.
double ncc_detrended(const float* a, const WindowFit& fa, const float* b, const WindowFit& fb, int h) {
  const int W = 2 * h + 1, n = W * W;
  double sab = 0;
  for (int k = 0; k < n; ++k) sab += double(a[k]) * b[k];
  const double sdd = W * h * (h + 1) * (2 * h + 1) / 3.0;
  const double cov = sab - n * fa.mean * fb.mean - sdd * (fa.gx * fb.gx + fa.gy * fb.gy);
  if (fa.res_var <= 1e-9 || fb.res_var <= 1e-9) return -1;
  return cov / (n * std::sqrt(fa.res_var * fb.res_var));
}

void mean_std(const float* a, int n, double& mean, double& sd) {
  double s = 0, s2 = 0;
  for (int k = 0; k < n; ++k) s += a[k], s2 += double(a[k]) * a[k];
  mean = s / n;
  sd = std::sqrt(std::max(0.0, s2 / n - mean * mean));
}

}  // namespace

PatchExpander::PatchExpander(std::pmr::vector<pc::OrientedPoint>& pts, std::span<const ExpandView> views,
                             const Intrinsics& K, const ExpandParams& p, const ExpandFloor& floor,
                             std::span<const float> seed_offsets, std::pmr::memory_resource* mr)
    : pts_(pts), views_(views), offsets_(seed_offsets.size() == pts.size() ? seed_offsets : std::span<const float>()), K_(K), p_(p), floor_(floor), mr_(mr), bits_(mr), drop_(mr), gen_(mr), reach_(mr) {
  original_ = pts_.size();
  const int W = 2 * p_.half_window + 1;
  ref_.resize(static_cast<std::size_t>(W * W));
  other_.resize(ref_.size());
  Y_.resize(ref_.size());
  for (const ExpandView& v : views_) centres_.push_back(camera_centre(v.cam));
  order_.reserve(views_.size());
}

bool PatchExpander::cell_of(const Vec3& x, std::size_t& c) const {
  int q[3];
  for (int k = 0; k < 3; ++k) {
    q[k] = static_cast<int>(std::floor((x[k] - lo_[k]) / p_.cell_m));
    if (q[k] < 0 || q[k] >= dims_[k]) return false;
  }
  c = (static_cast<std::size_t>(q[2]) * static_cast<std::size_t>(dims_[1]) + static_cast<std::size_t>(q[1])) *
          static_cast<std::size_t>(dims_[0]) + static_cast<std::size_t>(q[0]);
  return true;
}

bool PatchExpander::occupied(const Vec3& x) const {
  std::size_t c;
  if (!cell_of(x, c)) return true;  // off the grid: never grown into
  return (bits_[c >> 6] >> (c & 63)) & 1u;
}

void PatchExpander::occupy(const Vec3& x) {
  std::size_t c;
  if (cell_of(x, c)) bits_[c >> 6] |= std::uint64_t{1} << (c & 63);
}

double PatchExpander::height(const Vec3& x) const {
  const double h = floor_.up.dot(x);
  return floor_.plane ? h + floor_.offset : h - floor_min_;
}

StepState PatchExpander::step(const Budget& budget) {
  return run_units(budget, st_.us, [&] { return phase_ == Phase::done; }, [&] { unit(); });
}

void PatchExpander::unit() {
  switch (phase_) {
    case Phase::bounds: {
      if (pts_.empty() || views_.size() < 2 || pts_.size() >= pts_.capacity()) {
        st_.skipped = true;
        phase_ = Phase::done;
        return;
      }
      Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
      floor_min_ = 1e9;
      for (const auto& q : pts_) {
        const Vec3 x(q.x, q.y, q.z);
        lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
        floor_min_ = std::min(floor_min_, floor_.up.dot(x));
      }
      lo_ = lo - Vec3::Constant(kMarginM);
      std::size_t cells = 1;
      for (int k = 0; k < 3; ++k) {
        dims_[k] = static_cast<int>(std::ceil((hi[k] - lo[k] + 2 * kMarginM) / p_.cell_m)) + 1;
        cells *= static_cast<std::size_t>(dims_[k]);
      }
      if (cells > kMaxCells) {
        st_.skipped = true;
        phase_ = Phase::done;
        return;
      }
      bits_.assign((cells + 63) / 64, 0);
      if (p_.drop_unverified) drop_.assign((original_ + 63) / 64, 0);
      gen_.reserve(std::min(p_.max_new, pts_.capacity() - pts_.size()));
      reach_.reserve(gen_.capacity());
      phase_ = Phase::mark;
      return;
    }
    case Phase::mark: {
      const std::size_t end = std::min(original_, next_ + 8192);
      for (; next_ < end; ++next_) occupy(Vec3(pts_[next_].x, pts_[next_].y, pts_[next_].z));
      if (next_ >= original_) {
        next_ = 0;
        phase_ = Phase::grow;
      }
      return;
    }
    case Phase::grow: {
      for (int k = 0; k < p_.chunk && next_ < pts_.size(); ++k) grow_from(next_++);
      if (next_ >= pts_.size() || pts_.size() >= pts_.capacity() || pts_.size() - original_ >= p_.max_new) {
        next_ = 0;
        phase_ = st_.dropped > 0 ? Phase::compact : Phase::done;
      }
      return;
    }
    case Phase::compact: {
      // The original points judged off the surface go; the rest keep their order.
      const std::size_t end = std::min(pts_.size(), next_ + 8192);
      for (; next_ < end; ++next_)
        if (next_ >= original_ || !((drop_[next_ >> 6] >> (next_ & 63)) & 1u)) pts_[write_++] = pts_[next_];
      if (next_ >= pts_.size()) {
        pts_.resize(write_);
        phase_ = Phase::done;
      }
      return;
    }
    case Phase::done: return;
  }
}

void PatchExpander::grow_from(std::size_t i) {
  ++st_.seeds;
  const pc::OrientedPoint q = pts_[i];
  Vec3 x(q.x, q.y, q.z);
  Vec3 n(q.nx, q.ny, q.nz);
  if (n.squaredNorm() < 1e-12) return;
  n.normalize();
  bool must_verify = p_.verify_seeds && i < original_;
  if (i < original_ && !offsets_.empty()) {
    if (std::isnan(offsets_[i])) {
      if (!p_.weak_seeds) {
        ++st_.weak_seeds;
        return;
      }
      must_verify = true;  // not fitted at the refit's radius: it seeds from where it is if its views agree
    } else {
      x += static_cast<double>(offsets_[i]) * n;  // onto its neighbours' plane
    }
  }
  const int gen = i < original_ ? 0 : gen_[i - original_];
  const int reach = i < original_ ? 0 : reach_[i - original_];
  if (p_.max_reach > 0 && reach >= p_.max_reach) {
    ++st_.rej_reach;
    return;
  }
  if (desk_like(x, n)) {
    ++st_.weak_seeds;
    return;
  }
  if (i < original_ && p_.seed_min_cells > 0) {
    int cells = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          std::size_t c;
          cells += cell_of(x + p_.cell_m * Vec3(dx, dy, dz), c) && ((bits_[c >> 6] >> (c & 63)) & 1u);
        }
    if (cells < p_.seed_min_cells) {
      ++st_.weak_seeds;
      return;
    }
  }
  seed_ = x;
  Vec3 u = n.unitOrthogonal(), w = n.cross(u);
  bool verified = !must_verify;
  for (int d = 0; d < p_.directions; ++d) {
    if (pts_.size() >= pts_.capacity() || pts_.size() - original_ >= p_.max_new) return;
    const double a = 2 * kPi * d / p_.directions;
    const Vec3 X = x + p_.step_m * (std::cos(a) * u + std::sin(a) * w);
    if (occupied(X) || occupied(X + p_.cell_m * n) || occupied(X - p_.cell_m * n)) continue;
    if (!verified) {
      // The seed itself must hold in the views facing it: a point the dense pair placed a few
      // mm off the surface finds no depth near its own where the other views agree.
      const Judgement j = judge(x, n, true, true);
      const bool ok = j.verdict == Verdict::textured ? std::abs(j.shift) <= p_.verify_max_shift : j.verdict == Verdict::plain;
      if (!ok) {
        ++st_.unverified_seeds;
        // No depth near it (textured) or not all its views (plain) agree: off the surface.
        const bool off = j.verdict == Verdict::ncc_fail || j.verdict == Verdict::plain_fail;
        if (i < original_ && p_.drop_unverified && off) {
          drop_[i >> 6] |= std::uint64_t{1} << (i & 63);
          ++st_.dropped;
        }
        return;
      }
      verified = true;
    }
    ++st_.candidates;
    if (desk_like(X, n)) {
      ++st_.rej_desk;
      continue;
    }
    if (height(X) < (floor_.plane ? p_.floor_margin_m : 0.0) ||
        (floor_.radius > 0 && (X - floor_.centre - floor_.up.dot(X - floor_.centre) * floor_.up).norm() > floor_.radius)) {
      ++st_.rej_floor;
      continue;
    }
    Vec3 Xa;
    int ga = 0, ref = -1;
    if (!try_candidate(X, n, gen, Xa, ga, ref)) continue;
    occupy(Xa);
    // Colour: the reference view at the point's projection (colour may be stored smaller).
    const ExpandView& v = views_[static_cast<std::size_t>(ref)];
    const Vec3 c = v.cam.R * Xa + v.cam.t;
    const double px = K_.fx * c.x() / c.z() + K_.cx, py = K_.fy * c.y() / c.z() + K_.cy;
    const cv::Mat& g = v.frame.gray;
    const cv::Mat& rgb = v.frame.rgb;
    const int gx = std::clamp(static_cast<int>(px), 0, g.cols - 1), gy = std::clamp(static_cast<int>(py), 0, g.rows - 1);
    const std::uint8_t* col = rgb.ptr<std::uint8_t>(gy * rgb.rows / g.rows) + 3 * (gx * rgb.cols / g.cols);
    pc::OrientedPoint op;
    op.x = static_cast<float>(Xa.x()), op.y = static_cast<float>(Xa.y()), op.z = static_cast<float>(Xa.z());
    op.nx = static_cast<float>(n.x()), op.ny = static_cast<float>(n.y()), op.nz = static_cast<float>(n.z());
    op.r = col[0], op.g = col[1], op.b = col[2];
    op.has_color = true;
    pts_.push_back(op);
    gen_.push_back(static_cast<std::uint8_t>(ga));
    reach_.push_back(static_cast<std::uint8_t>(std::min(255, reach + 1)));
  }
}

bool PatchExpander::sample(int v, const Vec3* Y, float* out) const {
  const ExpandView& view = views_[static_cast<std::size_t>(v)];
  const cv::Mat& g = view.frame.gray;
  const std::size_t step = g.step[0];
  const int n = static_cast<int>(ref_.size());
  for (int k = 0; k < n; ++k) {
    const Vec3 c = view.cam.R * Y[k] + view.cam.t;
    if (c.z() <= 1e-6) return false;
    const double x = K_.fx * c.x() / c.z() + K_.cx, y = K_.fy * c.y() / c.z() + K_.cy;
    if (!(x >= 0 && y >= 0 && x < g.cols - 1 && y < g.rows - 1)) return false;
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
    const std::uint8_t* r0 = g.data + static_cast<std::size_t>(y0) * step + x0;
    const std::uint8_t* r1 = r0 + step;
    const float top = r0[0] + ax * static_cast<float>(r0[1] - r0[0]);
    const float bot = r1[0] + ax * static_cast<float>(r1[1] - r1[0]);
    out[k] = top + ay * (bot - top);
  }
  return true;
}

bool PatchExpander::try_candidate(const Vec3& X, const Vec3& n, int gen, Vec3& out, int& out_gen, int& ref) {
  ++st_.tried;
  const Judgement j = judge(X, n, gen < p_.plain_generations, false);
  ref = j.ref;
  switch (j.verdict) {
    case Verdict::no_views: ++st_.rej_views; return false;
    case Verdict::plain_fail: ++st_.rej_plain; return false;
    case Verdict::ncc_fail: ++st_.rej_ncc; return false;
    case Verdict::depth_edge: ++st_.rej_edge; return false;
    case Verdict::plain:
      out = X;
      out_gen = gen + 1;
      ++st_.plain;
      return true;
    case Verdict::textured:
      if (p_.max_plane_gap_m > 0 && std::abs(n.dot(j.at - seed_)) > p_.max_plane_gap_m) {
        ++st_.rej_gap;
        return false;
      }
      out = j.at;
      out_gen = 0;
      ++st_.textured;
      return true;
  }
  return false;
}

PatchExpander::Judgement PatchExpander::judge(const Vec3& X, const Vec3& n, bool plain_allowed, bool seed) {
  Judgement j;
  // The views that face the point and hold it in their image, most frontal first.
  const double cos_max = std::cos(deg2rad(p_.max_view_deg));
  order_.clear();
  const int h = p_.half_window;
  for (std::size_t v = 0; v < views_.size(); ++v) {
    const Vec3 d = centres_[v] - X;
    const double c = n.dot(d) / d.norm();
    if (c < cos_max) continue;
    const Vec3 xc = views_[v].cam.R * X + views_[v].cam.t;
    if (xc.z() <= 1e-6) continue;
    const double px = K_.fx * xc.x() / xc.z() + K_.cx, py = K_.fy * xc.y() / xc.z() + K_.cy;
    const cv::Mat& g = views_[v].frame.gray;
    if (px < h + 3 || py < h + 3 || px >= g.cols - h - 3 || py >= g.rows - h - 3) continue;
    order_.emplace_back(-c, static_cast<int>(v));
  }
  if (static_cast<int>(order_.size()) < 1 + p_.min_views) return j;
  const std::size_t keep = std::min(order_.size(), static_cast<std::size_t>(1 + p_.max_views));
  std::partial_sort(order_.begin(), order_.begin() + static_cast<std::ptrdiff_t>(keep), order_.end());
  order_.resize(keep);
  const double share = seed ? p_.seed_plain_share : 0.0;
  j.ref = order_[0].second;
  const BaCamera& rc = views_[static_cast<std::size_t>(j.ref)].cam;
  const Vec3& C = centres_[static_cast<std::size_t>(j.ref)];
  const Vec3 xc = rc.R * X + rc.t;
  const double px = K_.fx * xc.x() / xc.z() + K_.cx, py = K_.fy * xc.y() / xc.z() + K_.cy;
  // The window's rays in the world frame, put on the plane through P with normal n.
  const int W = 2 * h + 1, N = W * W;
  auto place = [&](const Vec3& P) {
    for (int dy = -h, k = 0; dy <= h; ++dy)
      for (int dx = -h; dx <= h; ++dx, ++k) {
        const Vec3 dir = rc.R.transpose() * pixel_ray(K_, px + dx, py + dy);
        const double den = n.dot(dir);
        Y_[static_cast<std::size_t>(k)] = std::abs(den) < 1e-9 ? P : Vec3(C + dir * (n.dot(P - C) / den));
      }
  };
  place(X);
  if (!sample(j.ref, Y_.data(), ref_.data())) return j;
  double rmean, rsd;
  mean_std(ref_.data(), N, rmean, rsd);
  const WindowFit rf = fit_window(ref_.data(), h);
  if (p_.detrend) rsd = std::sqrt(rf.res_var);
  if (rsd < p_.min_texture) {
    // Plain: the same plain patch in the other views (a Lambertian surface's grey level does
    // not change with the view), within the chain's reach of a textured point.
    j.verdict = Verdict::plain_fail;
    if (!plain_allowed) return j;
    int agree = 0, sampled = 0;
    for (std::size_t k = 1; k < order_.size(); ++k) {
      if (!sample(order_[k].second, Y_.data(), other_.data())) continue;
      ++sampled;
      double m, sd;
      mean_std(other_.data(), N, m, sd);
      if (p_.detrend) {
        // The same shading ramp, sampled at the same surface points, from every side.
        const WindowFit of = fit_window(other_.data(), h);
        agree += std::sqrt(of.res_var) < p_.plain_max_std && std::abs(of.mean - rf.mean) <= p_.plain_mean_tol &&
                 h * std::abs(of.gx - rf.gx) <= p_.plain_mean_tol && h * std::abs(of.gy - rf.gy) <= p_.plain_mean_tol;
      } else {
        agree += sd < p_.plain_max_std && std::abs(m - rmean) <= p_.plain_mean_tol;
      }
    }
    if (agree >= p_.min_views && agree >= share * sampled) j.verdict = Verdict::plain, j.at = X;
    return j;
  }
  // Textured: the depth along the reference ray where most views agree (then the best mean).
  const Vec3 ray = (X - C).normalized();
  int best_n = -1, best_k = 0;
  double best_s = -2;
  Vec3 best = X;
  for (int s = -p_.depth_steps; s <= p_.depth_steps; ++s) {
    const Vec3 P = X + (s * p_.depth_step_m) * ray;
    place(P);
    int agree = 0;
    double sum = 0;
    for (std::size_t k = 1; k < order_.size(); ++k) {
      if (!sample(order_[k].second, Y_.data(), other_.data())) continue;
      const double c = p_.detrend ? ncc_detrended(ref_.data(), rf, other_.data(), fit_window(other_.data(), h), h)
                                  : ncc(ref_.data(), other_.data(), N);
      agree += c >= p_.min_ncc;
      sum += c;
    }
    if (agree > best_n || (agree == best_n && sum > best_s)) best_n = agree, best_s = sum, best = P, best_k = s;
  }
  j.shift = best_k;
  j.at = best;
  if (best_n < p_.min_views) j.verdict = Verdict::ncc_fail;
  else if (p_.reject_depth_edge && p_.depth_steps > 0 && std::abs(best_k) == p_.depth_steps) j.verdict = Verdict::depth_edge;
  else j.verdict = Verdict::textured;
  return j;
}

}  // namespace magpie::model
