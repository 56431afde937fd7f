#include "algo/model/tracker.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace magpie::model {
namespace {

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

}  // namespace

void describe(const cv::Mat& gray, FrameFeatures& f) {
  constexpr int kPatch = 31, kBorder = 32;
  std::vector<cv::KeyPoint> kps;
  kps.reserve(f.px.size());
  f.desc.assign(f.px.size() * kDescBytes, 0);
  f.has_desc.assign(f.px.size(), 0);
  for (int i = 0; i < f.size(); ++i) {
    cv::Point2f p = f.px[static_cast<std::size_t>(i)];
    if (p.x < kBorder || p.y < kBorder || p.x >= gray.cols - kBorder || p.y >= gray.rows - kBorder) continue;
    cv::KeyPoint k(p, kPatch, centroid_angle(gray, p, kPatch / 2), 0.f, 0, i);
    kps.push_back(k);
  }
  if (kps.empty()) return;
  // One level, no detection: ORB only describes the corners we give it.
  cv::Ptr<cv::ORB> orb = cv::ORB::create(static_cast<int>(kps.size()), 1.2f, 1, kBorder, 0, 2, cv::ORB::HARRIS_SCORE, kPatch);
  cv::Mat d;
  orb->compute(gray, kps, d);
  for (int r = 0; r < d.rows; ++r) {
    int i = kps[static_cast<std::size_t>(r)].class_id;
    std::memcpy(&f.desc[static_cast<std::size_t>(i) * kDescBytes], d.ptr(r), kDescBytes);
    f.has_desc[static_cast<std::size_t>(i)] = 1;
  }
}

Status Tracker::add_frame(const cv::Mat& gray, FrameFeatures& out) {
  if (gray.empty() || gray.type() != CV_8UC1) return Error::make(Err::bad_argument, "tracker needs an 8-bit gray frame");
  try {
    cv::Size win(p_.klt_window, p_.klt_window);
    std::vector<cv::Mat> pyr;
    cv::buildOpticalFlowPyramid(gray, pyr, win, p_.klt_levels);

    std::vector<cv::Point2f> px;
    std::vector<std::int32_t> chain;
    if (p_.sequential && !prev_px_.empty()) {
      std::vector<cv::Point2f> fwd, back;
      std::vector<std::uint8_t> st1, st2;
      std::vector<float> err;
      cv::TermCriteria tc(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
      cv::calcOpticalFlowPyrLK(prev_pyr_, pyr, prev_px_, fwd, st1, err, win, p_.klt_levels, tc);
      back = prev_px_;
      cv::calcOpticalFlowPyrLK(pyr, prev_pyr_, fwd, back, st2, err, win, p_.klt_levels, tc,
                               cv::OPTFLOW_USE_INITIAL_FLOW);
      std::vector<cv::Point2f> a, b;
      std::vector<std::int32_t> ids;
      for (std::size_t i = 0; i < fwd.size(); ++i) {
        if (!st1[i] || !st2[i]) continue;
        cv::Point2f d = back[i] - prev_px_[i];
        if (d.dot(d) > p_.fb_max_px * p_.fb_max_px) continue;
        if (fwd[i].x < 1 || fwd[i].y < 1 || fwd[i].x > gray.cols - 2 || fwd[i].y > gray.rows - 2) continue;
        a.push_back(prev_px_[i]);
        b.push_back(fwd[i]);
        ids.push_back(prev_chain_[i]);
      }
      // Tracks that slid along an edge or jumped to a look-alike break the epipolar geometry.
      std::vector<std::uint8_t> inl(a.size(), 1);
      if (a.size() >= 8) {
        cv::Mat F = cv::findFundamentalMat(a, b, cv::FM_RANSAC, p_.epipolar_px, 0.999, 1000, inl);
        if (F.empty() || inl.size() != a.size()) inl.assign(a.size(), 1);
      }
      for (std::size_t i = 0; i < b.size(); ++i)
        if (inl[i]) {
          px.push_back(b[i]);
          chain.push_back(ids[i]);
        }
    }
    tracked_last_ = static_cast<int>(px.size());

    // Births in the empty regions.
    int want = p_.max_features - static_cast<int>(px.size());
    if (want > p_.max_features / 10) {
      cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(255));
      for (const cv::Point2f& q : px) cv::circle(mask, q, static_cast<int>(p_.min_distance), cv::Scalar(0), -1);
      std::vector<cv::Point2f> born;
      cv::goodFeaturesToTrack(gray, born, want, p_.quality, p_.min_distance, mask, 3, false);
      if (!born.empty()) {
        cv::cornerSubPix(gray, born, cv::Size(4, 4), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
        for (const cv::Point2f& q : born) {
          px.push_back(q);
          chain.push_back(next_chain_++);
        }
      }
    }

    out.px.assign(px.begin(), px.end());
    out.chain.assign(chain.begin(), chain.end());
    describe(gray, out);

    prev_pyr_ = std::move(pyr);
    prev_px_ = std::move(px);
    prev_chain_ = std::move(chain);
    ++frames_;
    return ok_status();
  } catch (const cv::Exception& e) {
    return Error::make(Err::internal, "tracking frame %d: %s", frames_, e.what());
  }
}

}  // namespace magpie::model
