#include "algo/model/pair_matcher.hpp"

#include <opencv2/calib3d.hpp>
#include <bit>
#include <cstring>

namespace magpie::model {
namespace {

#if defined(__x86_64__)
#define MAGPIE_POPCNT __attribute__((target("popcnt")))
#else
#define MAGPIE_POPCNT
#endif

// Brute-force Hamming matching of 256-bit descriptors in one pass over the distance table:
// each row keeps its best and second best (ratio test), each column its best (mutual check).
// OpenCV's BFMatcher pays a call per distance; this is a tight loop with hardware popcount.
MAGPIE_POPCNT void match_rows(const std::uint8_t* A, const int* ia, int na, const std::uint8_t* B, const int* ib, int nb,
                              float ratio, int max_d, std::vector<std::pair<int, int>>& out) {
  std::vector<int> col_best(static_cast<std::size_t>(nb), 1 << 20), col_arg(static_cast<std::size_t>(nb), -1);
  std::vector<int> row_arg(static_cast<std::size_t>(na), -1), row_ok(static_cast<std::size_t>(na), 0);
  for (int i = 0; i < na; ++i) {
    std::uint64_t a[4];
    std::memcpy(a, A + static_cast<std::size_t>(ia[i]) * kDescBytes, kDescBytes);
    int b1 = 1 << 20, b2 = 1 << 20, arg = -1;
    for (int j = 0; j < nb; ++j) {
      std::uint64_t b[4];
      std::memcpy(b, B + static_cast<std::size_t>(ib[j]) * kDescBytes, kDescBytes);
      int d = std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
              std::popcount(a[3] ^ b[3]);
      if (d < b1) {
        b2 = b1;
        b1 = d;
        arg = j;
      } else if (d < b2) {
        b2 = d;
      }
      if (d < col_best[static_cast<std::size_t>(j)]) {
        col_best[static_cast<std::size_t>(j)] = d;
        col_arg[static_cast<std::size_t>(j)] = i;
      }
    }
    row_arg[static_cast<std::size_t>(i)] = arg;
    row_ok[static_cast<std::size_t>(i)] = arg >= 0 && b1 <= max_d && b1 < ratio * b2;
  }
  for (int i = 0; i < na; ++i) {
    int j = row_arg[static_cast<std::size_t>(i)];
    if (row_ok[static_cast<std::size_t>(i)] && col_arg[static_cast<std::size_t>(j)] == i) out.emplace_back(ia[i], ib[j]);
  }
}

// Guided matching: with the pair's epipolar geometry known, a corner in a may only match corners
// of b near its epipolar line, so the ratio test runs among few candidates and far more true
// matches survive at wide baselines (22 degree rings), mutual best still required.
MAGPIE_POPCNT void match_guided(const FrameFeatures& fa, const std::vector<int>& ia, const FrameFeatures& fb,
                                const std::vector<int>& ib, const cv::Matx33d& F, double max_px, float ratio, int max_d,
                                std::vector<std::pair<int, int>>& out) {
  const int na = static_cast<int>(ia.size()), nb = static_cast<int>(ib.size());
  std::vector<int> col_best(static_cast<std::size_t>(nb), 1 << 20), col_arg(static_cast<std::size_t>(nb), -1);
  std::vector<int> row_arg(static_cast<std::size_t>(na), -1), row_ok(static_cast<std::size_t>(na), 0);
  for (int i = 0; i < na; ++i) {
    const cv::Point2f& p = fa.px[static_cast<std::size_t>(ia[static_cast<std::size_t>(i)])];
    cv::Vec3d l = F * cv::Vec3d(p.x, p.y, 1.0);
    double n = std::hypot(l[0], l[1]);
    if (n < 1e-12) continue;
    l /= n;
    std::uint64_t a[4];
    std::memcpy(a, fa.desc.data() + static_cast<std::size_t>(ia[static_cast<std::size_t>(i)]) * kDescBytes, kDescBytes);
    int b1 = 1 << 20, b2 = 1 << 20, arg = -1;
    for (int j = 0; j < nb; ++j) {
      const cv::Point2f& q = fb.px[static_cast<std::size_t>(ib[static_cast<std::size_t>(j)])];
      if (std::abs(l[0] * q.x + l[1] * q.y + l[2]) > max_px) continue;
      std::uint64_t b[4];
      std::memcpy(b, fb.desc.data() + static_cast<std::size_t>(ib[static_cast<std::size_t>(j)]) * kDescBytes, kDescBytes);
      int d = std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
              std::popcount(a[3] ^ b[3]);
      if (d < b1) {
        b2 = b1;
        b1 = d;
        arg = j;
      } else if (d < b2) {
        b2 = d;
      }
      if (d < col_best[static_cast<std::size_t>(j)]) {
        col_best[static_cast<std::size_t>(j)] = d;
        col_arg[static_cast<std::size_t>(j)] = i;
      }
    }
    row_arg[static_cast<std::size_t>(i)] = arg;
    row_ok[static_cast<std::size_t>(i)] = arg >= 0 && b1 <= max_d && b1 < ratio * b2;
  }
  for (int i = 0; i < na; ++i) {
    int j = row_arg[static_cast<std::size_t>(i)];
    if (row_ok[static_cast<std::size_t>(i)] && col_arg[static_cast<std::size_t>(j)] == i)
      out.emplace_back(ia[static_cast<std::size_t>(i)], ib[static_cast<std::size_t>(j)]);
  }
}

void described(const FrameFeatures& f, int limit, std::vector<int>& index) {
  index.clear();
  for (int i = 0; i < f.size() && static_cast<int>(index.size()) < limit; ++i)
    if (f.has_desc[static_cast<std::size_t>(i)]) index.push_back(i);
}

}  // namespace

Result<PairMatches> match_pair(int a, const FrameFeatures& fa, int b, const FrameFeatures& fb,
                               const Intrinsics& K, const MatchParams& p) {
  PairMatches out;
  out.a = a;
  out.b = b;
  try {
    std::vector<int> ia, ib;
    described(fa, 1 << 30, ia);
    described(fb, 1 << 30, ib);
    if (static_cast<int>(ia.size()) < p.min_inliers || static_cast<int>(ib.size()) < p.min_inliers) return out;
    std::vector<std::pair<int, int>> cand;
    match_rows(fa.desc.data(), ia.data(), static_cast<int>(ia.size()), fb.desc.data(), ib.data(), static_cast<int>(ib.size()),
               p.ratio, p.max_hamming, cand);
    std::vector<cv::Point2f> pa, pb;
    for (auto [i, j] : cand) {
      pa.push_back(fa.px[static_cast<std::size_t>(i)]);
      pb.push_back(fb.px[static_cast<std::size_t>(j)]);
    }
    out.putative = static_cast<int>(cand.size());
    if (out.putative < p.min_putative) return out;
    // Fundamental-matrix RANSAC (7-point): an order of magnitude cheaper per hypothesis than the
    // 5-point essential solver and as good a filter; the intrinsics enter later, in SfM.
    (void)K;
    std::vector<std::uint8_t> inl;
    cv::Mat F = cv::findFundamentalMat(pa, pb, cv::FM_RANSAC, p.epipolar_px, 0.999, p.ransac_iterations, inl);
    if (F.empty() || inl.size() != cand.size()) return out;
    int n = 0;
    for (std::uint8_t v : inl) n += v ? 1 : 0;
    if (n < p.min_inliers) return out;
    if (!p.guided) {
      for (std::size_t k = 0; k < cand.size(); ++k)
        if (inl[k]) out.feats.push_back(cand[k]);
      return out;
    }
    // Refit F on the inliers, then match again along the epipolar lines.
    std::vector<cv::Point2f> qa, qb;
    for (std::size_t k = 0; k < cand.size(); ++k)
      if (inl[k]) {
        qa.push_back(pa[k]);
        qb.push_back(pb[k]);
      }
    cv::Mat F2 = cv::findFundamentalMat(qa, qb, cv::FM_8POINT);
    if (F2.rows != 3) F2 = F.rowRange(0, 3);
    cv::Matx33d Fm;
    F2.convertTo(cv::Mat(3, 3, CV_64F, Fm.val), CV_64F);
    match_guided(fa, ia, fb, ib, Fm, p.epipolar_px, p.guided_ratio, p.guided_max_hamming, out.feats);
    return out;
  } catch (const cv::Exception& e) {
    return Error::make(Err::internal, "matching frames %d-%d: %s", a, b, e.what());
  }
}

}  // namespace magpie::model

namespace magpie::model {

int coarse_similarity(const FrameFeatures& fa, const FrameFeatures& fb, int strongest, const MatchParams& p) {
  std::vector<int> ia, ib;
  described(fa, strongest, ia);
  described(fb, strongest, ib);
  std::vector<std::pair<int, int>> m;
  match_rows(fa.desc.data(), ia.data(), static_cast<int>(ia.size()), fb.desc.data(), ib.data(), static_cast<int>(ib.size()),
             p.ratio, p.max_hamming, m);
  return static_cast<int>(m.size());
}

}  // namespace magpie::model
