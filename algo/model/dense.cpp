#include "algo/model/dense.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "algo/model/triangulate.hpp"

namespace magpie::model {
namespace {

std::uint64_t edge_key(int a, int b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::min(a, b))) << 32) |
         static_cast<std::uint32_t>(std::max(a, b));
}

// NCC of the zero-mean template tz (n values, sqrt of their squares' sum tnorm; tmean their
// original mean) against the window of g whose samples sit at (cx, cy) + (ox[k], oy[k]) (the
// triangle's affine map, the same offsets for every pixel of it). The samples are taken about
// tmean, so the float sums stay small (a matching window differs from the template by a few
// grey levels) and NCC = sum(u tz) / (tnorm sqrt(sum(u^2) - sum(u)^2 / n)) loses nothing to
// float; sample coordinates are positive (the caller keeps the window inside g), so the
// integer cast is the floor.
inline double window_ncc(const cv::Mat& g, float cx, float cy, const float* tz, float tmean, const float* ox,
                         const float* oy, int n, double tnorm) {
  const std::uint8_t* base = g.data;
  const std::size_t step = g.step[0];
  float su = 0, su2 = 0, sut = 0;
  for (int k = 0; k < n; ++k) {
    const float x = cx + ox[k], y = cy + oy[k];
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const float ax = x - static_cast<float>(x0), ay = y - static_cast<float>(y0);
    const std::uint8_t* r0 = base + static_cast<std::size_t>(y0) * step + x0;
    const std::uint8_t* r1 = r0 + step;
    const float top = static_cast<float>(r0[0]) + ax * static_cast<float>(r0[1] - r0[0]);
    const float bot = static_cast<float>(r1[0]) + ax * static_cast<float>(r1[1] - r1[0]);
    const float u = top + ay * (bot - top) - tmean;
    su += u;
    su2 += u * u;
    sut += u * tz[k];
  }
  const double vb = static_cast<double>(su2) - static_cast<double>(su) * su / n;
  return vb > 1e-6 ? sut / (tnorm * std::sqrt(vb)) : -1;
}

// The share of a (2h+1)^2 window's grey-level variance that its least-squares linear ramp
// explains: the window is symmetric about its centre, so the ramp's slopes are
// sum(g dx) / sum(dx^2) and sum(g dy) / sum(dy^2), and it holds
// (sum(g dx)^2 + sum(g dy)^2) / sum(dx^2) of the sum of squares.
double ramp_variance(const float* w, int h, double ramp_norm) {
  double sgx = 0, sgy = 0;
  for (int dy = -h, k = 0; dy <= h; ++dy)
    for (int dx = -h; dx <= h; ++dx, ++k) {
      sgx += static_cast<double>(w[k]) * dx;
      sgy += static_cast<double>(w[k]) * dy;
    }
  const int n = (2 * h + 1) * (2 * h + 1);
  return (sgx * sgx + sgy * sgy) / (ramp_norm * n);
}

}  // namespace

double required_ncc(const DenseParams& p, double var) {
  if (p.noise_grey <= 0) return p.min_ncc;
  const double expected = 1 - p.noise_grey * p.noise_grey / var;
  return std::max(p.min_ncc_floor, p.min_ncc * expected);
}

std::size_t DensePair::Key::operator()(const cv::Point2f& q) const {
  std::uint32_t a, b;
  std::memcpy(&a, &q.x, 4);
  std::memcpy(&b, &q.y, 4);
  return (static_cast<std::size_t>(a) << 32) ^ b;
}

DensePair::DensePair(const DensePairInput& in, const Intrinsics& K, const DenseParams& p) : in_(in), K_(K), p_(p) {
  if (!in.a || !in.b || in.pa.size() != in.pb.size() || in.pa.size() != in.X.size()) {
    error_ = Error::make(Err::bad_argument, "dense pair: inconsistent input");
    failed_ = true;
    return;
  }
  if (in.pa.size() < 3) return;
  const cv::Mat& ga = in.a->gray;
  try {
    cv::Subdiv2D sub(cv::Rect(0, 0, ga.cols, ga.rows));
    for (std::size_t i = 0; i < in.pa.size(); ++i) {
      cv::Point2f q = in.pa[i];
      if (q.x <= 0 || q.y <= 0 || q.x >= ga.cols - 1 || q.y >= ga.rows - 1) continue;
      if (index_.count(q)) continue;
      index_.emplace(q, static_cast<int>(i));
      sub.insert(q);
    }
    sub.getTriangleList(tris_);
  } catch (const cv::Exception& e) {
    error_ = Error::make(Err::internal, "dense pair: %s", e.what());
    failed_ = true;
    return;
  }
  if (p.flat_edge_px > 0) {
    edge_opposite_.reserve(3 * tris_.size());
    for (const cv::Vec6f& t : tris_) {
      int id[3];
      if (!corner_ids(t, id)) continue;
      for (int k = 0; k < 3; ++k) edge_opposite_.emplace_back(edge_key(id[k], id[(k + 1) % 3]), id[(k + 2) % 3]);
    }
    std::sort(edge_opposite_.begin(), edge_opposite_.end());
  }
  // Fundamental matrix b <- a: l_b = F x_a.
  Mat3 Rr = in.cb.R * in.ca.R.transpose();
  Vec3 tr = in.cb.t - Rr * in.ca.t;
  Mat3 tx;
  tx << 0, -tr.z(), tr.y(), tr.z(), 0, -tr.x(), -tr.y(), tr.x(), 0;
  Mat3 Kinv;
  Kinv << 1 / K.fx, 0, -K.cx / K.fx, 0, 1 / K.fy, -K.cy / K.fy, 0, 0, 1;
  F_ = Kinv.transpose() * tx * Rr * Kinv;
  Ca_ = camera_centre(in.ca);
  if (p.vouch_share > 0 && p.curve_vouched) {
    // Every ordinary triangle's normal (the fill's edge and grazing limits), for the corners'.
    tri_ids_.assign(tris_.size(), {-1, -1, -1});
    tri_n_.assign(tris_.size(), Vec3::Zero());
    corner_tris_.reserve(3 * tris_.size());
    for (std::size_t ti = 0; ti < tris_.size(); ++ti) {
      int id[3];
      if (!corner_ids(tris_[ti], id)) continue;
      tri_ids_[ti] = {id[0], id[1], id[2]};
      for (int k = 0; k < 3; ++k) corner_tris_.emplace_back(id[k], static_cast<int>(ti));
      const cv::Vec6f& t = tris_[ti];
      double edge_px = 0, edge_m = 0;
      for (int k = 0; k < 3; ++k) {
        const int j = (k + 1) % 3;
        edge_px = std::max(edge_px, std::hypot(double(t[2 * k] - t[2 * j]), double(t[2 * k + 1] - t[2 * j + 1])));
        edge_m = std::max(edge_m, (in.X[static_cast<std::size_t>(id[k])] - in.X[static_cast<std::size_t>(id[j])]).norm());
      }
      if (edge_px > p.max_edge_px || edge_m > p.max_edge_m) continue;
      const Vec3& X0 = in.X[static_cast<std::size_t>(id[0])];
      Vec3 n = (in.X[static_cast<std::size_t>(id[1])] - X0).cross(in.X[static_cast<std::size_t>(id[2])] - X0);
      if (n.norm() < 1e-15) continue;
      n.normalize();
      const Vec3 view = (Ca_ - X0).normalized();
      if (n.dot(view) < 0) n = -n;
      if (angle_between_deg(n, view) > p.max_grazing_deg) continue;
      tri_n_[ti] = n;
    }
    std::sort(corner_tris_.begin(), corner_tris_.end());
  }
  const int W = 2 * p.half_window + 1;
  tpl_.resize(static_cast<std::size_t>(W * W));
  ofs_x_.resize(tpl_.size());
  ofs_y_.resize(tpl_.size());
  if (p.vouch_share > 0) {
    // A triangle's bounding box holds at most this many fill pixels (its edges are bounded).
    const double e = std::max(p.max_edge_px, p.flat_edge_px);
    const std::size_t side = static_cast<std::size_t>(e / std::max(1, p.stride)) + 2;
    plain_.reserve(side * side);
  }
}

StepState DensePair::step(const Budget& budget, std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st) {
  if (failed_) return StepState::failed;
  if (!counted_) {
    st.triangles += static_cast<int>(tris_.size());
    counted_ = true;
  }
  try {
    while (next_ < tris_.size()) {
      // A few triangles between deadline checks, fewer when they are large (a long flat one
      // holds several hundred pixels to match).
      const long pixels0 = st.pixels;
      for (int k = 0; k < 8 && next_ < tris_.size() && st.pixels - pixels0 < 600; ++k) {
        fill_triangle(next_++, out, st);
        if (st.full) {
          next_ = tris_.size();
          break;
        }
      }
      if (budget.expired()) break;
    }
  } catch (const cv::Exception& e) {
    error_ = Error::make(Err::internal, "dense pair: %s", e.what());
    failed_ = true;
    return StepState::failed;
  }
  return next_ < tris_.size() ? StepState::running : StepState::done;
}

bool DensePair::corner_ids(const cv::Vec6f& t, int id[3]) const {
  for (int k = 0; k < 3; ++k) {
    auto it = index_.find(cv::Point2f(t[2 * k], t[2 * k + 1]));
    if (it == index_.end()) return false;
    id[k] = it->second;
  }
  return true;
}

void DensePair::make_patch(const int id[3], const Vec3& n, Patch& c) const {
  c.curved = false;
  const Vec3* P[3] = {&in_.X[static_cast<std::size_t>(id[0])], &in_.X[static_cast<std::size_t>(id[1])],
                      &in_.X[static_cast<std::size_t>(id[2])]};
  c.X0 = *P[0];
  c.e1 = *P[1] - *P[0];
  c.e2 = *P[2] - *P[0];
  c.n = n;
  c.d00 = c.e1.dot(c.e1);
  c.d01 = c.e1.dot(c.e2);
  c.d11 = c.e2.dot(c.e2);
  c.den = c.d00 * c.d11 - c.d01 * c.d01;
  if (!(c.den > 1e-24) || corner_tris_.empty()) return;
  const double cos_max = std::cos(deg2rad(p_.curve_max_deg));
  for (int k = 0; k < 3; ++k) {
    Vec3 s = Vec3::Zero();
    int count = 0;
    auto it = std::lower_bound(corner_tris_.begin(), corner_tris_.end(), std::pair<int, int>(id[k], -1));
    for (; it != corner_tris_.end() && it->first == id[k]; ++it) {
      const Vec3& m = tri_n_[static_cast<std::size_t>(it->second)];
      if (m.squaredNorm() == 0 || m.dot(n) < cos_max) continue;
      // Weighted by the triangle's angle at the corner.
      const std::array<int, 3>& t = tri_ids_[static_cast<std::size_t>(it->second)];
      int o[2], no = 0;
      for (int j = 0; j < 3; ++j)
        if (t[static_cast<std::size_t>(j)] != id[k] && no < 2) o[no++] = t[static_cast<std::size_t>(j)];
      if (no < 2) continue;
      const Vec3 u = in_.X[static_cast<std::size_t>(o[0])] - *P[k], v = in_.X[static_cast<std::size_t>(o[1])] - *P[k];
      s += std::atan2(u.cross(v).norm(), u.dot(v)) * m;
      ++count;
    }
    if (count < p_.curve_min_tris || s.norm() < 1e-12) return;
    c.vn[k] = s.normalized();
  }
  for (int e = 0; e < 3; ++e) {
    const int j = (e + 1) % 3;
    const Vec3 d = *P[j] - *P[e];
    c.k[e] = (c.vn[j] - c.vn[e]).dot(d);
    if (std::abs(c.k[e]) / 8 > p_.curve_max_rise * d.norm()) return;
  }
  c.curved = true;
}

double DensePair::patch_rise(const Patch& c, const Vec3& Y, double l[3]) const {
  const Vec3 w = Y - c.X0;
  const double b1 = c.e1.dot(w), b2 = c.e2.dot(w);
  double u = std::clamp((c.d11 * b1 - c.d01 * b2) / c.den, 0.0, 1.0);
  double v = std::clamp((c.d00 * b2 - c.d01 * b1) / c.den, 0.0, 1.0);
  if (u + v > 1) {
    const double s = u + v;
    u /= s;
    v /= s;
  }
  l[0] = 1 - u - v;
  l[1] = u;
  l[2] = v;
  return 0.5 * (l[0] * l[1] * c.k[0] + l[1] * l[2] * c.k[1] + l[2] * l[0] * c.k[2]);
}

Vec3 DensePair::onto_patch(const Patch& c, const Vec3& X, Vec3& normal) const {
  const Vec3 r = (X - Ca_).normalized();
  const double nr = c.n.dot(r);
  double l[3];
  Vec3 Y = X;
  // The rise depends on where along the ray the point lands: a few fixed-point steps (the
  // ray is within max_grazing_deg of the normal, the rise varies slowly across the triangle).
  if (std::abs(nr) > 1e-3)
    for (int it = 0; it < 3; ++it) Y = Ca_ + ((patch_rise(c, Y, l) + c.n.dot(c.X0 - Ca_)) / nr) * r;
  patch_rise(c, Y, l);
  normal = (l[0] * c.vn[0] + l[1] * c.vn[1] + l[2] * c.vn[2]).normalized();
  if (!(normal.dot(c.n) > 0)) normal = c.n;
  return Y;
}

bool DensePair::flat_neighbourhood(const int id[3], const Vec3& n, const Vec3& X0) const {
  int neighbours = 0;
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t key = edge_key(id[k], id[(k + 1) % 3]);
    auto it = std::lower_bound(edge_opposite_.begin(), edge_opposite_.end(), std::pair<std::uint64_t, int>(key, -1));
    for (; it != edge_opposite_.end() && it->first == key; ++it) {
      if (it->second == id[(k + 2) % 3]) continue;  // this triangle's own corner
      if (std::abs(n.dot(in_.X[static_cast<std::size_t>(it->second)] - X0)) > p_.flat_tol_m) return false;
      ++neighbours;
    }
  }
  return neighbours >= 2;
}

void DensePair::fill_triangle(std::size_t ti, std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st) {
  const cv::Vec6f& t = tris_[ti];
  const cv::Mat& ga = in_.a->gray;
  const cv::Mat& gb = in_.b->gray;
  const int h = p_.half_window, W = 2 * h + 1, S = p_.search_px;
  const int margin = h + S + 3;
  const double ramp_norm = W * h * (h + 1) * (2.0 * h + 1) / 3;  // sum of dx^2 over the window
  const BaCamera* cams[2] = {&in_.ca, &in_.cb};
    cv::Point2f v[3] = {{t[0], t[1]}, {t[2], t[3]}, {t[4], t[5]}};
    int id[3];
    if (!corner_ids(t, id)) return;
    bool proj = false;  // a corner placed by projection, not tracked (counted apart)
    if (!in_.projected.empty())
      for (int k = 0; k < 3; ++k) proj |= in_.projected[static_cast<std::size_t>(id[k])] != 0;
    double edge_px = 0;
    for (int k = 0; k < 3; ++k) {
      cv::Point2f e = v[k] - v[(k + 1) % 3];
      edge_px = std::max(edge_px, static_cast<double>(std::sqrt(e.dot(e))));
    }
    const bool flat_ok = p_.flat_edge_px > 0;
    if (edge_px > (flat_ok ? std::max(p_.max_edge_px, p_.flat_edge_px) : p_.max_edge_px)) return;
    const Vec3& X0 = in_.X[static_cast<std::size_t>(id[0])];
    const Vec3& X1 = in_.X[static_cast<std::size_t>(id[1])];
    const Vec3& X2 = in_.X[static_cast<std::size_t>(id[2])];
    const double edge_m = std::max({(X1 - X0).norm(), (X2 - X1).norm(), (X0 - X2).norm()});
    if (edge_m > (flat_ok ? std::max(p_.max_edge_m, p_.flat_edge_m) : p_.max_edge_m)) return;
    Vec3 n = (X1 - X0).cross(X2 - X0);
    if (n.norm() < 1e-15) return;
    n.normalize();
    const bool is_long = edge_px > p_.max_edge_px || edge_m > p_.max_edge_m;
    if (is_long && !flat_neighbourhood(id, n, X0)) return;
    Vec3 view = (Ca_ - X0).normalized();
    if (n.dot(view) < 0) n = -n;  // orient towards the camera that sees it
    if (angle_between_deg(n, view) > p_.max_grazing_deg) return;
    ++st.triangles_used;
    st.flat_used += is_long;
    st.projected_used += proj;
    const long acc0 = st.accepted;
    Patch patch;
    if (p_.curve_vouched && p_.vouch_share > 0) make_patch(id, n, patch);
    const bool curve_test = patch.curved && p_.curve_test;
    long tested = 0;  // pixels with texture enough to match
    plain_.clear();

    cv::Point2f src[3] = {v[0], v[1], v[2]};
    cv::Point2f dst[3] = {in_.pb[static_cast<std::size_t>(id[0])], in_.pb[static_cast<std::size_t>(id[1])],
                          in_.pb[static_cast<std::size_t>(id[2])]};
    cv::Matx23d A = cv::getAffineTransform(src, dst);
    // The search window in b is the template warped by A: it must stay inside b wherever it
    // is sampled (a corner projected far off, or a sliver, stretches it well past 2h+1).
    const double margin_bx = std::max<double>(margin, S + 3 + h * (std::abs(A(0, 0)) + std::abs(A(0, 1))));
    const double margin_by = std::max<double>(margin, S + 3 + h * (std::abs(A(1, 0)) + std::abs(A(1, 1))));
    if (!std::isfinite(margin_bx + margin_by + A(0, 2) + A(1, 2))) return;
    // The warped window's sample offsets in b, the same for every pixel of the triangle.
    for (int dy = -h, k = 0; dy <= h; ++dy)
      for (int dx = -h; dx <= h; ++dx, ++k) {
        ofs_x_[static_cast<std::size_t>(k)] = static_cast<float>(A(0, 0) * dx + A(0, 1) * dy);
        ofs_y_[static_cast<std::size_t>(k)] = static_cast<float>(A(1, 0) * dx + A(1, 1) * dy);
      }
    // Barycentric rasterisation over the bounding box.
    int x0 = std::max(margin, static_cast<int>(std::ceil(std::min({v[0].x, v[1].x, v[2].x}))));
    int x1 = std::min(ga.cols - margin, static_cast<int>(std::floor(std::max({v[0].x, v[1].x, v[2].x}))));
    int y0 = std::max(margin, static_cast<int>(std::ceil(std::min({v[0].y, v[1].y, v[2].y}))));
    int y1 = std::min(ga.rows - margin, static_cast<int>(std::floor(std::max({v[0].y, v[1].y, v[2].y}))));
    x0 += (p_.stride - x0 % p_.stride) % p_.stride;
    y0 += (p_.stride - y0 % p_.stride) % p_.stride;
    double den = (v[1].y - v[2].y) * (v[0].x - v[2].x) + (v[2].x - v[1].x) * (v[0].y - v[2].y);
    if (std::abs(den) < 1e-9) return;
    for (int y = y0; y <= y1; y += p_.stride)
      for (int x = x0; x <= x1; x += p_.stride) {
        double l0 = ((v[1].y - v[2].y) * (x - v[2].x) + (v[2].x - v[1].x) * (y - v[2].y)) / den;
        double l1 = ((v[2].y - v[0].y) * (x - v[2].x) + (v[0].x - v[2].x) * (y - v[2].y)) / den;
        if (l0 < 0 || l1 < 0 || l0 + l1 > 1) continue;
        ++st.pixels;
        // Template from view a, zero-mean.
        double sum = 0, sum2 = 0;
        for (int dy = -h, k = 0; dy <= h; ++dy) {
          const std::uint8_t* row = ga.ptr<std::uint8_t>(y + dy);
          for (int dx = -h; dx <= h; ++dx, ++k) {
            float g = row[x + dx];
            tpl_[static_cast<std::size_t>(k)] = g;
            sum += g;
            sum2 += double(g) * g;
          }
        }
        double mean = sum / (W * W), var = sum2 / (W * W) - mean * mean;
        // With the noise modelled, the window's texture is what is left after its linear ramp:
        // NCC takes a ramp for a match at every shift along it, so a shaded but blank face
        // would pass on its shading alone (the built-in plain box was modelled).
        const double texture_var = p_.noise_grey > 0 ? var - ramp_variance(tpl_.data(), h, ramp_norm) : var;
        if (texture_var < p_.min_texture * p_.min_texture) {
          ++st.rej_texture;
          const int every = std::max(1, p_.vouch_every) * p_.stride;
          if (x % every == 0 && y % every == 0 && plain_.size() < plain_.capacity())
            plain_.emplace_back(x, y);  // never grows
          continue;
        }
        ++tested;
        const double ncc_needed = required_ncc(p_, texture_var);
        double tnorm = std::sqrt(var * W * W);
        const float tmean = static_cast<float>(mean);
        for (float& g : tpl_) g -= tmean;
        // Affine prediction, snapped onto the epipolar line.
        Vec3 l;
        Vec2 q;
        if (!predict_on_epipolar(A, x, y, l, q)) continue;
        Vec2 d(-l.y(), l.x());
        if (q.x() < margin_bx || q.y() < margin_by || q.x() >= gb.cols - margin_bx || q.y() >= gb.rows - margin_by) {
          ++st.rej_edge;
          continue;
        }
        double best = -2, nccs[16];
        int bk = 0;
        for (int s = -S; s <= S; ++s) {
          const Vec2 c = q + s * d;
          const double ncc = window_ncc(gb, static_cast<float>(c.x()), static_cast<float>(c.y()), tpl_.data(), tmean,
                                        ofs_x_.data(), ofs_y_.data(), W * W, tnorm);
          nccs[s + S] = ncc;
          if (ncc > best) best = ncc, bk = s;
        }
        if (best < ncc_needed) {
          ++st.rej_ncc;
          continue;
        }
        if (bk == -S || bk == S) {
          ++st.rej_edge;
          continue;
        }
        double cm = nccs[bk + S - 1], c0 = nccs[bk + S], cp = nccs[bk + S + 1];
        double curv = cm - 2 * c0 + cp;
        double sub_s = bk + (curv < 0 ? 0.5 * (cm - cp) / curv : 0.0);
        Vec2 m = q + sub_s * d;
        Vec3 rays[2] = {pixel_ray(K_, x, y), pixel_ray(K_, m.x(), m.y())};
        Vec3 X;
        if (!triangulate_two(rays, cams, X)) continue;
        double depth = (in_.ca.R * X + in_.ca.t).z();
        double bary[3];
        const double rise = curve_test ? patch_rise(patch, X, bary) : 0.0;
        if (depth <= 0 || std::abs(n.dot(X - X0) - rise) > p_.plane_tol * depth) {
          ++st.rej_plane;
          continue;
        }
        if (!emit(x, y, X, n, out, st)) return;
        ++st.accepted;
      }
    if (proj) st.projected_accepted += st.accepted - acc0;
    // The plain pixels, on the word of the textured ones (DenseParams::vouch_share).
    const long matched = st.accepted - acc0;
    if (p_.vouch_share <= 0 || tested < p_.vouch_min || double(matched) < p_.vouch_share * double(tested)) return;
    for (const cv::Point& px : plain_) {
      Vec3 l;
      Vec2 q;
      if (!predict_on_epipolar(A, px.x, px.y, l, q)) continue;
      if (!(q.x() >= 0 && q.y() >= 0 && q.x() < gb.cols - 1 && q.y() < gb.rows - 1)) continue;
      Vec3 rays[2] = {pixel_ray(K_, px.x, px.y), pixel_ray(K_, q.x(), q.y())};
      Vec3 X;
      if (!triangulate_two(rays, cams, X)) continue;
      const double depth = (in_.ca.R * X + in_.ca.t).z();
      if (depth <= 0 || std::abs(n.dot(X - X0)) > p_.plane_tol * depth) continue;
      Vec3 nc = n;
      if (patch.curved) X = onto_patch(patch, X, nc);
      if (!emit(px.x, px.y, X, p_.curve_normals ? nc : n, out, st)) return;
      ++st.vouched;
      st.vouched_curved += patch.curved;
    }
}

bool DensePair::predict_on_epipolar(const cv::Matx23d& A, int x, int y, Vec3& l, Vec2& q) const {
  l = F_ * Vec3(x, y, 1);
  const double ln = std::hypot(l.x(), l.y());
  if (ln < 1e-12) return false;
  l /= ln;
  q = Vec2(A(0, 0) * x + A(0, 1) * y + A(0, 2), A(1, 0) * x + A(1, 1) * y + A(1, 2));
  q -= (l.x() * q.x() + l.y() * q.y() + l.z()) * Vec2(l.x(), l.y());
  return true;
}

bool DensePair::emit(int x, int y, const Vec3& X, const Vec3& n, std::pmr::vector<pc::OrientedPoint>& out,
                     DenseStats& st) {
  if (out.size() >= out.capacity()) {
    st.full = true;
    return false;
  }
  // The colour image may be stored smaller than the grey one (the firmware keeps it at a
  // quarter of the size): sample it at the same relative position.
  const cv::Mat& ga = in_.a->gray;
  const cv::Mat& rgb = in_.a->rgb;
  const std::uint8_t* c = rgb.ptr<std::uint8_t>(y * rgb.rows / ga.rows) + 3 * (x * rgb.cols / ga.cols);
  pc::OrientedPoint op;
  op.x = static_cast<float>(X.x());
  op.y = static_cast<float>(X.y());
  op.z = static_cast<float>(X.z());
  op.nx = static_cast<float>(n.x());
  op.ny = static_cast<float>(n.y());
  op.nz = static_cast<float>(n.z());
  op.r = c[0];
  op.g = c[1];
  op.b = c[2];
  op.has_color = true;
  out.push_back(op);
  return true;
}

Status densify_pair(const DensePairInput& in, const Intrinsics& K, const DenseParams& p,
                    std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st) {
  DensePair pair(in, K, p);
  if (pair.step(Budget::unlimited(), out, st) == StepState::failed) return pair.error();
  return ok_status();
}

}  // namespace magpie::model
