#include "algo/model/tracker.hpp"

#include "algo/model/pair_matcher.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace magpie::model {
namespace {

constexpr int kPatch = 31, kBorder = 32;
// A crop for ORB must hold the blur and the patch of every keypoint in it, and keep each
// keypoint at least kBorder from its edge (ORB drops the others).
constexpr int kCropMargin = kBorder + 8;

// Orientation of the patch around p by its intensity centroid (Rosin), in degrees: makes the
// descriptor invariant to the camera rolling about its axis between far-apart views.
float centroid_angle(const cv::Mat& gray, cv::Point2f p, int radius) {
  int cx = cvRound(p.x), cy = cvRound(p.y);
  double m01 = 0, m10 = 0;
  for (int dy = -radius; dy <= radius; ++dy) {
    const std::uint8_t* row = gray.ptr<std::uint8_t>(cy + dy);
    int span = static_cast<int>(std::sqrt(double(radius * radius - dy * dy)));
    for (int dx = -span; dx <= span; ++dx) {
      double v = row[cx + dx];
      m10 += dx * v;
      m01 += dy * v;
    }
  }
  double a = std::atan2(m01, m10) * 180.0 / CV_PI;
  return static_cast<float>(a < 0 ? a + 360.0 : a);
}

bool describable(const cv::Mat& gray, cv::Point2f p) {
  return p.x >= kBorder && p.y >= kBorder && p.x < gray.cols - kBorder && p.y < gray.rows - kBorder;
}

}  // namespace

void describe_range(const cv::Mat& gray, FrameFeatures& f, int begin, int end) {
  std::vector<cv::KeyPoint> kps;
  int y0 = gray.rows, y1 = 0, x0 = gray.cols, x1 = 0;
  for (int i = begin; i < end; ++i) {
    cv::Point2f p = f.px[static_cast<std::size_t>(i)];
    if (!describable(gray, p)) continue;
    kps.emplace_back(p, kPatch, centroid_angle(gray, p, kPatch / 2), 0.f, 0, i);
    y0 = std::min(y0, cvFloor(p.y)), y1 = std::max(y1, cvCeil(p.y));
    x0 = std::min(x0, cvFloor(p.x)), x1 = std::max(x1, cvCeil(p.x));
  }
  if (kps.empty()) return;
  // ORB blurs all the image it is given: give it only the crop around these keypoints. The
  // margin makes the descriptors the same as on the whole frame.
  cv::Rect crop(cv::Point(std::max(0, x0 - kCropMargin), std::max(0, y0 - kCropMargin)),
                cv::Point(std::min(gray.cols, x1 + kCropMargin + 1), std::min(gray.rows, y1 + kCropMargin + 1)));
  cv::Mat sub = gray(crop).clone();
  for (cv::KeyPoint& k : kps) k.pt -= cv::Point2f(static_cast<float>(crop.x), static_cast<float>(crop.y));
  // One level, no detection: ORB only describes the corners we give it.
  cv::Ptr<cv::ORB> orb = cv::ORB::create(static_cast<int>(kps.size()), 1.2f, 1, kBorder, 0, 2, cv::ORB::HARRIS_SCORE, kPatch);
  cv::Mat d;
  orb->compute(sub, kps, d);
  for (int r = 0; r < d.rows; ++r) {
    int i = kps[static_cast<std::size_t>(r)].class_id;
    std::memcpy(&f.desc[static_cast<std::size_t>(i) * kDescBytes], d.ptr(r), kDescBytes);
    f.has_desc[static_cast<std::size_t>(i)] = 1;
  }
}

void describe(const cv::Mat& gray, FrameFeatures& f) {
  f.desc.assign(f.px.size() * kDescBytes, 0);
  f.has_desc.assign(f.px.size(), 0);
  describe_range(gray, f, 0, f.size());
}

void EpipolarRansac::start(std::vector<cv::Point2f> a, std::vector<cv::Point2f> b, double px, int unit_iterations, int max_iterations) {
  a_ = std::move(a), b_ = std::move(b);
  px_ = px;
  unit_ = std::max(1, unit_iterations);
  max_ = std::max(unit_, max_iterations);
  units_ = 0, best_ = -1, iterations_ = 0;
  order_.resize(a_.size());
  std::iota(order_.begin(), order_.end(), std::size_t{0});
}

bool EpipolarRansac::step() {
  const std::size_t n = std::min(a_.size(), b_.size());
  if (n < 8) return true;
  const std::vector<cv::Point2f>* pa = &a_;
  const std::vector<cv::Point2f>* pb = &b_;
  if (units_ > 0) {
    std::mt19937 rng(1000003u * static_cast<unsigned>(units_) + 17u);
    std::shuffle(order_.begin(), order_.end(), rng);
    sa_.clear(), sb_.clear();
    for (std::size_t k = 0; k < n; ++k) sa_.push_back(a_[order_[k]]), sb_.push_back(b_[order_[k]]);
    pa = &sa_, pb = &sb_;
  }
  const int iters = static_cast<int>(std::min<long>(unit_, max_ - iterations_));
  ++units_;
  iterations_ += iters;
  std::vector<std::uint8_t> inl;
  cv::Mat F = cv::findFundamentalMat(*pa, *pb, cv::FM_RANSAC, px_, 0.999, iters, inl);
  if (F.rows == 3 && F.cols == 3) {
    cv::Matx33d Fm;
    F.convertTo(cv::Mat(3, 3, CV_64F, Fm.val), CV_64F);
    const double t2 = px_ * px_;
    int count = 0;
    for (std::size_t i = 0; i < n; ++i) count += epipolar_error2(Fm, a_[i], b_[i]) <= t2;
    if (count > best_) best_ = count, F_ = Fm;
  }
  // Hypotheses needed for 0.999 confidence at the best model's inlier share (as OpenCV's
  // RANSAC stops inside a unit).
  const double w = std::max(0, best_) / static_cast<double>(n);
  const double need = w >= 1 ? 1 : (w <= 0 ? 1e18 : std::log(1 - 0.999) / std::log(1 - std::pow(w, 7)));
  return static_cast<double>(iterations_) >= std::min(need, static_cast<double>(max_));
}

Status Tracker::add_frame(const cv::Mat& gray, FrameFeatures& out) {
  Status s = begin_frame(gray, out);
  if (!s) return s;
  for (;;) {
    auto r = step_unit();
    if (!r) return r.error();
    if (*r) return ok_status();
  }
}

Status Tracker::begin_frame(const cv::Mat& gray, FrameFeatures& out, bool keyframe, cv::Vec3f roi) {
  if (gray.empty() || gray.type() != CV_8UC1) return Error::make(Err::bad_argument, "tracker needs an 8-bit gray frame");
  if (in_frame()) return Error::make(Err::busy, "frame %d still being tracked", frames_);
  gray_ = gray;
  out_ = &out;
  keyframe_ = keyframe;
  roi_ = p_.roi_quality > 0 ? roi : cv::Vec3f();
  px_.clear();
  chain_.clear();
  ransac_started_ = false;
  cursor_ = 0;
  level_ = 0;
  level_row_ = 0;
  phase_ = p_.descriptor == Descriptor::rootsift && !p_.sequential ? Phase::sift : Phase::pyramid;
  return ok_status();
}

Result<bool> Tracker::step_unit() {
  if (!in_frame()) return Error::make(Err::bad_argument, "no frame begun");
  work_ = UnitWork{};
  if (phase_ == Phase::sift) return sift_unit();
  try {
    unit();
  } catch (const cv::Exception& e) {
    phase_ = Phase::idle;
    return Error::make(Err::internal, "tracking frame %d: %s", frames_, e.what());
  }
  return !in_frame();
}

void Tracker::unit() {
  const cv::Size win(p_.klt_window, p_.klt_window);
  const cv::TermCriteria tc(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, std::max(1, p_.klt_iterations), 0.01);
  const cv::TermCriteria tc_back(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                 std::max(1, p_.klt_back_iterations < 0 ? p_.klt_iterations : p_.klt_back_iterations), 0.01);
  const int back_levels = p_.klt_back_levels < 0 ? p_.klt_levels : std::min(p_.klt_back_levels, p_.klt_levels);
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, p_.chunk_points));
  switch (phase_) {
    case Phase::idle: return;
    case Phase::sift: return;  // sift_unit()
    case Phase::pyramid:
      // Level by level (level 0 in strips), each with the border LK reads beyond the image.
      if (!pyramid_level_unit()) level_ = 0, level_row_ = 0, phase_ = Phase::derivatives;
      return;
    case Phase::derivatives:
      if (!derivative_strip_unit()) start_tracking();
      return;
    case Phase::lk_forward:
    case Phase::lk_backward: {
      // Forward: every feature of the previous frame. Backward: only those the forward pass
      // kept inside the frame (the others die whatever the backward pass says). Each point is
      // tracked on its own, so the batches do not change any result; LK's residual error is
      // not asked for (nothing reads it, and it costs a window pass per point).
      const bool fw = phase_ == Phase::lk_forward;
      const std::size_t n = fw ? prev_px_.size() : back_idx_.size(), e = std::min(n, cursor_ + chunk);
      std::vector<cv::Point2f> from, to;
      for (std::size_t k = cursor_; k < e; ++k) {
        const std::size_t i = fw ? k : back_idx_[k];
        from.push_back(fw ? prev_px_[i] : fwd_[i]);
        to.push_back(prev_px_[i]);
      }
      std::vector<std::uint8_t> st;
      if (fw)
        cv::calcOpticalFlowPyrLK(prev_pyr_, pyr_, from, to, st, cv::noArray(), win, p_.klt_levels, tc);
      else
        cv::calcOpticalFlowPyrLK(pyr_, prev_pyr_, from, to, st, cv::noArray(), win, back_levels, tc_back, cv::OPTFLOW_USE_INITIAL_FLOW);
      for (std::size_t k = cursor_; k < e; ++k) {
        const std::size_t i = fw ? k : back_idx_[k];
        (fw ? fwd_ : back_)[i] = to[k - cursor_];
        (fw ? st1_ : st2_)[i] = st[k - cursor_];
      }
      work_.points = static_cast<int>(e - cursor_);
      cursor_ = e;
      if (cursor_ < n) return;
      cursor_ = 0;
      auto inside = [&](cv::Point2f q) { return q.x >= 1 && q.y >= 1 && q.x <= gray_.cols - 2 && q.y <= gray_.rows - 2; };
      if (fw) {
        back_idx_.clear();
        for (std::size_t i = 0; i < prev_px_.size(); ++i)
          if (st1_[i] && inside(fwd_[i])) back_idx_.push_back(i);
        phase_ = Phase::lk_backward;
        return;
      }
      cand_a_.clear(), cand_b_.clear(), cand_id_.clear();
      for (const std::size_t i : back_idx_) {
        if (!st2_[i]) continue;
        cv::Point2f d = back_[i] - prev_px_[i];
        if (d.dot(d) > p_.fb_max_px * p_.fb_max_px) continue;
        cand_a_.push_back(prev_px_[i]);
        cand_b_.push_back(fwd_[i]);
        cand_id_.push_back(prev_chain_[i]);
      }
      phase_ = Phase::epipolar;
      return;
    }
    case Phase::epipolar: {
      // Tracks that slid along an edge or jumped to a look-alike break the epipolar geometry.
      // The RANSAC runs on an even sample of the tracks, a bounded number of hypotheses per unit
      // (EpipolarRansac), then every track is classified against the model found.
      const std::size_t n = cand_a_.size();
      if (n >= 8) {
        if (!ransac_started_) {
          const std::size_t cap = static_cast<std::size_t>(std::max(8, p_.epipolar_sample));
          const std::size_t stride = (n + cap - 1) / cap;
          std::vector<cv::Point2f> sa, sb;
          for (std::size_t i = 0; i < n; i += stride) sa.push_back(cand_a_[i]), sb.push_back(cand_b_[i]);
          ransac_.start(std::move(sa), std::move(sb), p_.epipolar_px, p_.epipolar_unit_iterations, p_.epipolar_iterations);
          ransac_started_ = true;
        }
        const bool done = ransac_.step();
        work_.points = static_cast<int>(std::min<std::size_t>(n, static_cast<std::size_t>(std::max(8, p_.epipolar_sample))));
        if (!done) return;
      }
      ransac_started_ = false;
      std::vector<std::uint8_t> keep(n, 1);
      if (n >= 8 && ransac_.has_model()) {
        const double t2 = p_.epipolar_px * p_.epipolar_px;
        for (std::size_t i = 0; i < n; ++i) keep[i] = epipolar_error2(ransac_.model(), cand_a_[i], cand_b_[i]) <= t2;
      }
      for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) px_.push_back(cand_b_[i]), chain_.push_back(cand_id_[i]);
      tracked_last_ = static_cast<int>(px_.size());
      start_births();
      return;
    }
    case Phase::response: {
      // Minimum-eigenvalue corner response strip by strip (a strip is a view into the frame, so
      // the filters see the rows around it: the result is that of the whole frame at once).
      const int r0 = static_cast<int>(cursor_), r1 = std::min(gray_.rows, r0 + std::max(1, p_.strip_rows));
      cv::Mat dst = eig_.rowRange(r0, r1);
      cv::cornerMinEigenVal(gray_.rowRange(r0, r1), dst, 3, 3);
      double mx = 0;
      cv::minMaxLoc(dst, nullptr, &mx);
      eig_max_ = std::max(eig_max_, static_cast<float>(mx));
      work_.pixels = static_cast<long>(r1 - r0) * gray_.cols;
      cursor_ = static_cast<std::size_t>(r1);
      if (r1 == gray_.rows) cursor_ = 0, phase_ = Phase::candidates;
      return;
    }
    case Phase::candidates: {
      // Local maxima (3x3) above the quality level, as goodFeaturesToTrack keeps them.
      const int r0 = static_cast<int>(cursor_), r1 = std::min(gray_.rows, r0 + std::max(1, p_.strip_rows));
      cv::Mat strip = eig_.rowRange(r0, r1), dil;
      cv::dilate(strip, dil, cv::Mat());
      const float thresh = static_cast<float>(roi_[2] > 0 ? std::min(p_.quality, p_.roi_quality) : p_.quality) * eig_max_;
      for (int y = std::max(r0, 1); y < std::min(r1, gray_.rows - 1); ++y) {
        const float* e = eig_.ptr<float>(y);
        const float* d = dil.ptr<float>(y - r0);
        for (int x = 1; x < gray_.cols - 1; ++x)
          if (e[x] > thresh && e[x] == d[x]) corners_.push_back({e[x], x, y});
      }
      work_.pixels = static_cast<long>(r1 - r0) * gray_.cols;
      cursor_ = static_cast<std::size_t>(r1);
      if (r1 == gray_.rows) cursor_ = 0, phase_ = Phase::select;
      return;
    }
    case Phase::select: {
      // Strongest first, none nearer than min_distance to a tracked or an accepted corner.
      if (roi_[2] > 0) rank_roi_first();
      std::sort(corners_.begin(), corners_.end(), [](const Corner& a, const Corner& b) {
        return a.v != b.v ? a.v > b.v : (a.y != b.y ? a.y < b.y : a.x < b.x);
      });
      const double md = std::max(1.0, p_.min_distance);
      const int cell = static_cast<int>(std::ceil(md));
      const int gw = (gray_.cols + cell - 1) / cell, gh = (gray_.rows + cell - 1) / cell;
      std::vector<std::vector<cv::Point2f>> grid(static_cast<std::size_t>(gw * gh));
      auto cell_of = [&](cv::Point2f p) {
        int cx = std::clamp(static_cast<int>(p.x) / cell, 0, gw - 1), cy = std::clamp(static_cast<int>(p.y) / cell, 0, gh - 1);
        return std::pair{cx, cy};
      };
      auto free_at = [&](cv::Point2f p) {
        auto [cx, cy] = cell_of(p);
        for (int y = std::max(0, cy - 1); y <= std::min(gh - 1, cy + 1); ++y)
          for (int x = std::max(0, cx - 1); x <= std::min(gw - 1, cx + 1); ++x)
            for (const cv::Point2f& q : grid[static_cast<std::size_t>(y * gw + x)]) {
              cv::Point2f d = p - q;
              if (d.dot(d) < md * md) return false;
            }
        return true;
      };
      auto put = [&](cv::Point2f p) {
        auto [cx, cy] = cell_of(p);
        grid[static_cast<std::size_t>(cy * gw + cx)].push_back(p);
      };
      for (const cv::Point2f& q : px_) put(q);
      int born = 0;
      for (const Corner& c : corners_) {
        if (born >= want_) break;
        cv::Point2f p(static_cast<float>(c.x), static_cast<float>(c.y));
        if (!free_at(p)) continue;
        put(p);
        px_.push_back(p);
        chain_.push_back(next_chain_++);
        ++born;
      }
      work_.points = static_cast<int>(corners_.size());
      corners_.clear();
      cursor_ = born_begin_;
      phase_ = Phase::subpix;
      return;
    }
    case Phase::subpix: {
      const std::size_t e = std::min(px_.size(), cursor_ + chunk);
      if (e > cursor_) {
        std::vector<cv::Point2f> part(px_.begin() + static_cast<long>(cursor_), px_.begin() + static_cast<long>(e));
        cv::cornerSubPix(gray_, part, cv::Size(4, 4), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, std::max(1, p_.subpix_iterations), p_.subpix_eps));
        std::copy(part.begin(), part.end(), px_.begin() + static_cast<long>(cursor_));
      }
      work_.points = static_cast<int>(e - cursor_);
      cursor_ = e;
      if (cursor_ < px_.size()) return;
      // Describe in row order so that each unit's crop is a narrow band of the frame.
      out_->px.assign(px_.begin(), px_.end());
      out_->chain.assign(chain_.begin(), chain_.end());
      out_->has_desc.assign(px_.size(), 0);
      if (!keyframe_) {
        out_->desc.clear();
        return finish();
      }
      out_->desc.assign(px_.size() * kDescBytes, 0);
      cursor_ = 0;
      phase_ = Phase::describe;
      return;
    }
    case Phase::describe: {
      // Features [cursor_, e) in y order: at most chunk_points, and a band of at most
      // strip_rows rows, so the crop ORB blurs is bounded too.
      if (cursor_ == 0) {
        corners_.clear();
        for (std::size_t i = 0; i < px_.size(); ++i)
          corners_.push_back({px_[i].y, static_cast<int>(i), 0});
        std::sort(corners_.begin(), corners_.end(), [](const Corner& a, const Corner& b) {
          return a.v != b.v ? a.v < b.v : a.x < b.x;
        });
      }
      const std::size_t n = corners_.size();
      std::size_t e = cursor_;
      while (e < n && e - cursor_ < chunk && corners_[e].v - corners_[cursor_].v <= static_cast<float>(p_.strip_rows)) ++e;
      // The unit's features, gathered into a temporary FrameFeatures view by index.
      FrameFeatures part;
      for (std::size_t k = cursor_; k < e; ++k) part.px.push_back(px_[static_cast<std::size_t>(corners_[k].x)]);
      part.desc.assign(part.px.size() * kDescBytes, 0);
      part.has_desc.assign(part.px.size(), 0);
      describe_range(gray_, part, 0, part.size());
      for (std::size_t k = cursor_; k < e; ++k) {
        const std::size_t i = static_cast<std::size_t>(corners_[k].x), j = k - cursor_;
        std::memcpy(&out_->desc[i * kDescBytes], &part.desc[j * kDescBytes], kDescBytes);
        out_->has_desc[i] = part.has_desc[j];
      }
      work_.points = static_cast<int>(e - cursor_);
      if (e > cursor_) {
        const int rows = std::min(gray_.rows, static_cast<int>(corners_[e - 1].v - corners_[cursor_].v) + 2 * kCropMargin + 2);
        work_.pixels = static_cast<long>(rows) * gray_.cols;
      }
      cursor_ = e;
      if (cursor_ >= n) finish();
      return;
    }
  }
}

// The pyramid in the layout calcOpticalFlowPyrLK takes (as buildOpticalFlowPyramid makes it
// with derivatives): [image 0, derivative 0, image 1, ...], each a view into a buffer with a
// klt_window border (reflected for images, zero for derivatives).
bool Tracker::pyramid_level_unit() {
  const int levels = std::max(0, p_.klt_levels), bw = p_.klt_window, bh = p_.klt_window;
  if (level_ > levels) return false;
  if (level_ == 0 && level_row_ == 0 && pyr_.size() != static_cast<std::size_t>(2 * (levels + 1)))
    pyr_.assign(static_cast<std::size_t>(2 * (levels + 1)), cv::Mat());
  const cv::Size sz = level_ == 0 ? gray_.size()
                                  : cv::Size((pyr_[static_cast<std::size_t>(2 * (level_ - 1))].cols + 1) / 2,
                                             (pyr_[static_cast<std::size_t>(2 * (level_ - 1))].rows + 1) / 2);
  cv::Mat& img = pyr_[static_cast<std::size_t>(2 * level_)];
  cv::Mat& der = pyr_[static_cast<std::size_t>(2 * level_ + 1)];
  // pyr_ holds the pyramid of the frame before the previous one (finish() swaps them): its
  // buffers are reused when the frame size is the same, so no frame allocates (and faults in)
  // its pyramid afresh. A new buffer is not cleared here: the first two frames would each
  // fault in and zero 1.3 MB of level-0 derivatives in one unit (5 ms of thread CPU measured);
  // the image strips and the derivative strips (which zero their part of the border) touch it
  // a strip at a time instead.
  auto fits = [&](const cv::Mat& m, int type) {
    if (m.empty() || m.type() != type || m.size() != sz) return false;
    cv::Size whole;
    cv::Point ofs;
    m.locateROI(whole, ofs);
    return whole == cv::Size(sz.width + 2 * bw, sz.height + 2 * bh) && ofs == cv::Point(bw, bh);
  };
  if (level_row_ == 0 && !fits(img, CV_8UC1)) {
    cv::Mat buf(sz.height + 2 * bh, sz.width + 2 * bw, CV_8UC1);
    img = buf(cv::Rect(bw, bh, sz.width, sz.height));
  }
  if (level_row_ == 0 && !fits(der, CV_16SC2)) {
    cv::Mat dbuf(sz.height + 2 * bh, sz.width + 2 * bw, CV_16SC2);
    der = dbuf(cv::Rect(bw, bh, sz.width, sz.height));
  }
  if (level_ == 0) {
    const int r1 = std::min(sz.height, level_row_ + std::max(1, p_.strip_rows));
    gray_.rowRange(level_row_, r1).copyTo(img.rowRange(level_row_, r1));
    work_.pixels = static_cast<long>(r1 - level_row_) * sz.width;
    level_row_ = r1;
    if (level_row_ < sz.height) return true;
  } else {
    cv::Mat whole = img;  // pyrDown writes into the view without reallocating
    cv::pyrDown(pyr_[static_cast<std::size_t>(2 * (level_ - 1))], whole, sz);
    work_.pixels = static_cast<long>(sz.area()) * 4;  // reads four source pixels per output pixel
  }
  cv::Size whole;
  cv::Point ofs;
  img.locateROI(whole, ofs);
  cv::Mat buf(whole, CV_8UC1, const_cast<std::uint8_t*>(img.datastart), img.step[0]);
  cv::copyMakeBorder(img, buf, bh, bh, bw, bw, cv::BORDER_REFLECT_101 | cv::BORDER_ISOLATED);
  ++level_;
  level_row_ = 0;
  return level_ <= levels;
}

// Scharr derivatives (dx, dy interleaved, as LK wants them) strip by strip; each strip is a view
// into the bordered level, so the filter reads the real neighbouring rows (or the reflection).
bool Tracker::derivative_strip_unit() {
  const int levels = std::max(0, p_.klt_levels);
  if (level_ > levels) return false;
  const cv::Mat& img = pyr_[static_cast<std::size_t>(2 * level_)];
  cv::Mat& der = pyr_[static_cast<std::size_t>(2 * level_ + 1)];
  const int r1 = std::min(img.rows, level_row_ + std::max(1, p_.strip_rows));
  cv::Mat src = img.rowRange(level_row_, r1), dx, dy;
  cv::Scharr(src, dx, CV_16S, 1, 0);
  cv::Scharr(src, dy, CV_16S, 0, 1);
  cv::Mat out = der.rowRange(level_row_, r1);
  const cv::Mat parts[2] = {dx, dy};
  cv::merge(parts, 2, out);
  zero_derivative_border(der, level_row_, r1);
  work_.pixels = static_cast<long>(r1 - level_row_) * img.cols;
  level_row_ = r1;
  if (level_row_ >= img.rows) ++level_, level_row_ = 0;
  return level_ <= levels;
}

// LK reads a window's half beyond the image; there the derivatives are zero (as
// buildOpticalFlowPyramid leaves them). The border beside rows [r0, r1), and above or below
// them at the first or last strip.
void Tracker::zero_derivative_border(const cv::Mat& der, int r0, int r1) {
  cv::Size whole;
  cv::Point ofs;
  der.locateROI(whole, ofs);
  cv::Mat buf(whole, der.type(), const_cast<std::uint8_t*>(der.datastart), der.step[0]);
  const int top = r0 == 0 ? 0 : ofs.y + r0, bottom = r1 == der.rows ? whole.height : ofs.y + r1;
  buf(cv::Rect(0, top, ofs.x, bottom - top)).setTo(cv::Scalar::all(0));
  buf(cv::Rect(ofs.x + der.cols, top, whole.width - ofs.x - der.cols, bottom - top)).setTo(cv::Scalar::all(0));
  if (r0 == 0) buf(cv::Rect(0, 0, whole.width, ofs.y)).setTo(cv::Scalar::all(0));
  if (r1 == der.rows) buf(cv::Rect(0, ofs.y + der.rows, whole.width, whole.height - ofs.y - der.rows)).setTo(cv::Scalar::all(0));
}

bool Tracker::in_roi(int x, int y) const {
  const float dx = static_cast<float>(x) - roi_[0], dy = static_cast<float>(y) - roi_[1];
  return dx * dx + dy * dy <= roi_[2] * roi_[2];
}

// roi_quality: a candidate inside the object's region ranks by its share of the frame's best
// corner plus one, above every candidate outside (ranked by that share alone); each keeps only
// what passes its own level (roi_quality inside, quality outside).
void Tracker::rank_roi_first() {
  const float q_roi = static_cast<float>(p_.roi_quality) * eig_max_, q = static_cast<float>(p_.quality) * eig_max_;
  std::size_t w = 0;
  for (const Corner& c : corners_) {
    const bool inside = in_roi(c.x, c.y);
    if (c.v < (inside ? q_roi : q)) continue;
    corners_[w++] = {(inside ? 1 : 0) + c.v / eig_max_, c.x, c.y};
  }
  corners_.resize(w);
}

void Tracker::start_tracking() {
  cursor_ = 0;
  if (p_.sequential && !prev_px_.empty()) {
    fwd_.assign(prev_px_.size(), cv::Point2f());
    back_ = prev_px_;
    st1_.assign(prev_px_.size(), 0);
    st2_.assign(prev_px_.size(), 0);
    phase_ = Phase::lk_forward;
  } else {
    tracked_last_ = 0;
    start_births();
  }
}

void Tracker::start_births() {
  born_begin_ = px_.size();
  want_ = p_.max_features - static_cast<int>(px_.size());
  corners_.clear();
  cursor_ = 0;
  if (want_ > p_.max_features / 10 && (keyframe_ || want_ > p_.nonkey_birth_lost * p_.max_features)) {
    eig_.create(gray_.size(), CV_32FC1);
    eig_max_ = 0;
    phase_ = Phase::response;
  } else {
    want_ = 0;
    phase_ = Phase::subpix;
    cursor_ = born_begin_;
  }
}

Result<bool> Tracker::sift_unit() {
  Status s = detect_rootsift(gray_, p_.sift, *out_);
  if (!s) {
    phase_ = Phase::idle;
    return s.error();
  }
  // Unordered frames: every keypoint starts its own chain; only matches join them.
  out_->chain.clear();
  for (int i = 0; i < out_->size(); ++i) out_->chain.push_back(next_chain_++);
  work_.pixels = static_cast<long>(gray_.total());
  work_.points = out_->size();
  tracked_last_ = 0;
  finish();
  return true;
}

void Tracker::finish() {
  corners_.clear();
  prev_pyr_.swap(pyr_);
  prev_px_.swap(px_);
  prev_chain_.swap(chain_);
  gray_.release();
  out_ = nullptr;
  ++frames_;
  phase_ = Phase::idle;
}

}  // namespace magpie::model
