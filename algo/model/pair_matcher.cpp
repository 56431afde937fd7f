#include "algo/model/pair_matcher.hpp"

#include <opencv2/calib3d.hpp>
#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>
#include <random>
#include <climits>
#include <cstring>

#include "algo/model/sift_features.hpp"

namespace magpie::model {
static_assert(MatchParams{}.ransac_method == cv::USAC_FAST, "the default named in pair_matcher.hpp");
static_assert(kDescBytes == 4 * sizeof(std::uint64_t), "an ORB descriptor is four words");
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

// One range of rows [i0, i1) of the distance table between the described features of a and b:
// each row keeps its best and second best (ratio test), each column its best over all rows so
// far (mutual check once every row is done). With F (guided matching: the pair's epipolar
// geometry known), a corner of a only meets corners of b near its epipolar line, so the ratio
// test runs among few candidates and far more true matches survive at wide baselines.
MAGPIE_POPCNT long match_row_range(const FrameFeatures& fa, const std::vector<int>& ia, const FrameFeatures& fb,
                                   const std::vector<int>& ib, const cv::Matx33d* F, double max_px, float ratio, int max_d,
                                   std::size_t i0, std::size_t i1, std::vector<int>& col_best, std::vector<int>& col_arg,
                                   std::vector<int>& row_arg, std::vector<std::uint8_t>& row_ok) {
  const std::size_t nb = ib.size();
  long work = 0;
  for (std::size_t i = i0; i < i1; ++i) {
    cv::Vec3d l;
    if (F) {
      const cv::Point2f& p = fa.px[static_cast<std::size_t>(ia[i])];
      l = *F * cv::Vec3d(p.x, p.y, 1.0);
      double n = std::hypot(l[0], l[1]);
      if (n < 1e-12) continue;
      l /= n;
    }
    std::uint64_t a[4];
    std::memcpy(a, fa.desc.data() + static_cast<std::size_t>(ia[i]) * kDescBytes, kDescBytes);
    int b1 = 1 << 20, b2 = 1 << 20, arg = -1;
    for (std::size_t j = 0; j < nb; ++j) {
      if (F) {
        const cv::Point2f& q = fb.px[static_cast<std::size_t>(ib[j])];
        if (std::abs(l[0] * q.x + l[1] * q.y + l[2]) > max_px) continue;
      }
      std::uint64_t b[4];
      std::memcpy(b, fb.desc.data() + static_cast<std::size_t>(ib[j]) * kDescBytes, kDescBytes);
      int d = std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
              std::popcount(a[3] ^ b[3]);
      if (d < b1) {
        b2 = b1;
        b1 = d;
        arg = static_cast<int>(j);
      } else if (d < b2) {
        b2 = d;
      }
      if (d < col_best[j]) {
        col_best[j] = d;
        col_arg[j] = static_cast<int>(i);
      }
    }
    work += static_cast<long>(nb);
    row_arg[i] = arg;
    row_ok[i] = arg >= 0 && b1 <= max_d && b1 < ratio * b2;
  }
  return work;
}

// The unguided rows [i0, i0 + 4k) four at a time: each descriptor of b (gathered in ib order,
// four words each) is read once per four rows of a instead of once per row, and its column
// meets the four rows in their order, so every row's best, second best and every column's best
// come out as match_row_range finds them one row at a time. Returns the rows done.
MAGPIE_POPCNT std::size_t match_four_rows(const FrameFeatures& fa, const std::vector<int>& ia, const std::vector<std::uint64_t>& bw,
                                          float ratio, int max_d, std::size_t i0, std::size_t i1, std::vector<int>& col_best,
                                          std::vector<int>& col_arg, std::vector<int>& row_arg, std::vector<std::uint8_t>& row_ok) {
  const std::size_t nb = bw.size() / 4;
  std::size_t i = i0;
  for (; i + 4 <= i1; i += 4) {
    std::uint64_t a[4][4];
    for (int r = 0; r < 4; ++r) std::memcpy(a[r], fa.desc.data() + static_cast<std::size_t>(ia[i + static_cast<std::size_t>(r)]) * kDescBytes, kDescBytes);
    int b1[4] = {1 << 20, 1 << 20, 1 << 20, 1 << 20}, b2[4] = {1 << 20, 1 << 20, 1 << 20, 1 << 20}, arg[4] = {-1, -1, -1, -1};
    for (std::size_t j = 0; j < nb; ++j) {
      const std::uint64_t* b = &bw[4 * j];
      int d[4];
      for (int r = 0; r < 4; ++r)
        d[r] = std::popcount(a[r][0] ^ b[0]) + std::popcount(a[r][1] ^ b[1]) + std::popcount(a[r][2] ^ b[2]) +
               std::popcount(a[r][3] ^ b[3]);
      int& cb = col_best[j];
      for (int r = 0; r < 4; ++r) {
        if (d[r] < b1[r]) {
          b2[r] = b1[r];
          b1[r] = d[r];
          arg[r] = static_cast<int>(j);
        } else if (d[r] < b2[r]) {
          b2[r] = d[r];
        }
        if (d[r] < cb) {
          cb = d[r];
          col_arg[j] = static_cast<int>(i) + r;
        }
      }
    }
    for (int r = 0; r < 4; ++r) {
      row_arg[i + static_cast<std::size_t>(r)] = arg[r];
      row_ok[i + static_cast<std::size_t>(r)] = arg[r] >= 0 && b1[r] <= max_d && b1[r] < ratio * b2[r];
    }
  }
  return i - i0;
}

void described(const FrameFeatures& f, int limit, std::vector<int>& index) {
  index.clear();
  for (int i = 0; i < f.size() && static_cast<int>(index.size()) < limit; ++i)
    if (f.has_desc[static_cast<std::size_t>(i)]) index.push_back(i);
}

// Removes from `index` (features of f) those whose KLT chain also has a feature in g.
void drop_shared(const FrameFeatures& f, std::vector<int>& index, const FrameFeatures& g) {
  std::vector<std::int32_t> chains(g.chain.begin(), g.chain.end());
  std::sort(chains.begin(), chains.end());
  std::erase_if(index, [&](int i) { return std::binary_search(chains.begin(), chains.end(), f.chain[static_cast<std::size_t>(i)]); });
}

}  // namespace

PairMatchJob::PairMatchJob(int a, const FrameFeatures& fa, int b, const FrameFeatures& fb, const MatchParams& p)
    : fa_(fa), fb_(fb), p_(p) {
  out_.a = a;
  out_.b = b;
}

Result<bool> PairMatchJob::step_unit() {
  work_ = 0;
  try {
    unit();
  } catch (const cv::Exception& e) {
    phase_ = Phase::done;
    return Error::make(Err::internal, "matching frames %d-%d: %s", out_.a, out_.b, e.what());
  }
  return phase_ == Phase::done;
}

void PairMatchJob::start_rows(bool guided) {
  guided_ = guided;
  row_ = 0;
  col_best_.assign(ib_.size(), INT_MAX);
  col_arg_.assign(ib_.size(), -1);
  row_arg_.assign(ia_.size(), -1);
  row_ok_.assign(ia_.size(), 0);
  phase_ = guided ? Phase::guided : Phase::rows;
  b_words_.clear();
  if (!guided && fb_.kind == Descriptor::orb) {
    b_words_.resize(ib_.size() * 4);
    for (std::size_t j = 0; j < ib_.size(); ++j)
      std::memcpy(&b_words_[4 * j], fb_.desc.data() + static_cast<std::size_t>(ib_[j]) * kDescBytes, kDescBytes);
  }
}

void PairMatchJob::collect_mutual(std::vector<std::pair<int, int>>& out) const {
  for (std::size_t i = 0; i < ia_.size(); ++i) {
    int j = row_arg_[i];
    if (row_ok_[i] && col_arg_[static_cast<std::size_t>(j)] == static_cast<int>(i))
      out.emplace_back(ia_[i], ib_[static_cast<std::size_t>(j)]);
  }
}

void PairMatchJob::unit() {
  switch (phase_) {
    case Phase::index:
      described(fa_, 1 << 30, ia_);
      described(fb_, 1 << 30, ib_);
      if (p_.skip_shared_chains && fa_.chain.size() == fa_.px.size() && fb_.chain.size() == fb_.px.size()) {
        drop_shared(fa_, ia_, fb_);
        drop_shared(fb_, ib_, fa_);
      }
      if (static_cast<int>(ia_.size()) < p_.min_inliers || static_cast<int>(ib_.size()) < p_.min_inliers ||
          fa_.kind != fb_.kind) {
        phase_ = Phase::done;
        return;
      }
      if (fa_.kind == Descriptor::rootsift) {
        rootsift_floats(fa_, ia_, fa_float_);
        rootsift_floats(fb_, ib_, fb_float_);
      }
      start_rows(false);
      return;
    case Phase::rows:
    case Phase::guided: {
      const std::size_t e = std::min(ia_.size(), row_ + static_cast<std::size_t>(std::max(1, p_.chunk_rows)));
      cv::Matx33d F(F_);
      if (fa_.kind == Descriptor::rootsift)
        work_ = rootsift_row_range(fa_float_, fb_float_, p_.sift_ratio, row_, e, col_best_, col_arg_, row_arg_, row_ok_);
      else if (guided_)
        work_ = match_row_range(fa_, ia_, fb_, ib_, &F, p_.epipolar_px, p_.guided_ratio, p_.guided_max_hamming, row_, e,
                                col_best_, col_arg_, row_arg_, row_ok_);
      else {
        // Four rows at a time, the last few (fewer than four) one at a time.
        const std::size_t four = match_four_rows(fa_, ia_, b_words_, p_.ratio, p_.max_hamming, row_, e, col_best_, col_arg_, row_arg_, row_ok_);
        work_ = static_cast<long>(four * ib_.size()) +
                match_row_range(fa_, ia_, fb_, ib_, nullptr, 0, p_.ratio, p_.max_hamming, row_ + four, e, col_best_, col_arg_,
                                row_arg_, row_ok_);
      }
      row_ = e;
      if (row_ < ia_.size()) return;
      if (guided_) {
        collect_mutual(out_.feats);
        phase_ = Phase::done;
        return;
      }
      cand_.clear();
      collect_mutual(cand_);
      out_.putative = static_cast<int>(cand_.size());
      phase_ = out_.putative < p_.min_putative ? Phase::done : Phase::ransac;
      return;
    }
    case Phase::ransac: {
      // Fundamental-matrix RANSAC (7-point): an order of magnitude cheaper per hypothesis than
      // the 5-point essential solver and as good a filter; the intrinsics enter later, in SfM.
      // Its cost is bounded per unit: a few hundred hypotheses on a sample of the putative
      // matches, shuffled afresh each unit so units draw different hypotheses; each unit's model
      // is scored on all matches and the best kept, until the usual confidence bound is met.
      const std::size_t n = cand_.size(), cap = static_cast<std::size_t>(std::max(8, p_.ransac_sample));
      std::vector<std::size_t> order(n);
      std::iota(order.begin(), order.end(), std::size_t{0});
      std::mt19937 rng(static_cast<std::uint32_t>(1000003u * static_cast<unsigned>(ransac_units_) + 17u));
      std::shuffle(order.begin(), order.end(), rng);
      std::vector<cv::Point2f> sa, sb;
      for (std::size_t k = 0; k < std::min(n, cap); ++k) {
        sa.push_back(fa_.px[static_cast<std::size_t>(cand_[order[k]].first)]);
        sb.push_back(fb_.px[static_cast<std::size_t>(cand_[order[k]].second)]);
      }
      work_ = static_cast<long>(sa.size()) * std::max(1, p_.ransac_unit_iterations);
      ++ransac_units_;
      std::vector<std::uint8_t> inl;
      cv::Mat F = cv::findFundamentalMat(sa, sb, p_.ransac_method, p_.epipolar_px, 0.999, std::max(1, p_.ransac_unit_iterations), inl);
      if (F.rows == 3 && F.cols == 3) {
        cv::Matx33d Fm;
        F.convertTo(cv::Mat(3, 3, CV_64F, Fm.val), CV_64F);
        const double t2 = p_.epipolar_px * p_.epipolar_px;
        int count = 0;
        for (auto [i, j] : cand_)
          count += epipolar_error2(Fm, fa_.px[static_cast<std::size_t>(i)], fb_.px[static_cast<std::size_t>(j)]) <= t2;
        if (count > best_inliers_) best_inliers_ = count, std::memcpy(best_F_, Fm.val, sizeof best_F_);
      }
      const double w = std::max(0, best_inliers_) / static_cast<double>(std::max<std::size_t>(1, n));
      const double need = w >= 1 ? 1 : (w <= 0 ? 1e18 : std::log(1 - 0.999) / std::log(1 - std::pow(w, 7)));
      const double done_iters = static_cast<double>(ransac_units_) * std::max(1, p_.ransac_unit_iterations);
      // At least a few units even when the first looks confident: a unit's early stop counts
      // on its own sample, and the models after more draws are measurably better (temple arc).
      const double min_iters = static_cast<double>(std::max(1, p_.ransac_min_units)) * std::max(1, p_.ransac_unit_iterations);
      if (done_iters >= std::min(std::max(need, min_iters), static_cast<double>(p_.ransac_iterations))) finish_ransac();
      return;
    }
    case Phase::done:
      return;
  }
}

void PairMatchJob::finish_ransac() {
  phase_ = Phase::done;
  if (best_inliers_ < p_.min_inliers) return;
  cv::Matx33d Fm(best_F_);
  const double t2 = p_.epipolar_px * p_.epipolar_px;
  std::vector<std::pair<int, int>> in;
  auto classify = [&](const cv::Matx33d& F) {
    in.clear();
    for (auto [i, j] : cand_)
      if (epipolar_error2(F, fa_.px[static_cast<std::size_t>(i)], fb_.px[static_cast<std::size_t>(j)]) <= t2)
        in.emplace_back(i, j);
  };
  // The minimal-sample model, refitted on all its inliers (least squares, 8-point) and the
  // matches classified again: the refit is what a whole-set RANSAC's model would be.
  classify(Fm);
  for (int pass = 0; pass < 2 && static_cast<int>(in.size()) >= 8; ++pass) {
    std::vector<cv::Point2f> qa, qb;
    for (auto [i, j] : in) qa.push_back(fa_.px[static_cast<std::size_t>(i)]), qb.push_back(fb_.px[static_cast<std::size_t>(j)]);
    cv::Mat F2 = cv::findFundamentalMat(qa, qb, cv::FM_8POINT);
    if (F2.rows != 3 || F2.cols != 3) break;
    cv::Matx33d Fr;
    F2.convertTo(cv::Mat(3, 3, CV_64F, Fr.val), CV_64F);
    const std::size_t before = in.size();
    std::vector<std::pair<int, int>> keep = in;
    classify(Fr);
    if (in.size() < before) {
      in = std::move(keep);
      break;
    }
    Fm = Fr;
  }
  if (static_cast<int>(in.size()) < p_.min_inliers) return;
  if (!p_.guided || fa_.kind != Descriptor::orb) {  // guided re-matching is written for ORB
    out_.feats = std::move(in);
    return;
  }
  // Match again along the epipolar lines of the refitted model.
  std::memcpy(F_, Fm.val, sizeof F_);
  start_rows(true);
}

Result<PairMatches> match_pair(int a, const FrameFeatures& fa, int b, const FrameFeatures& fb,
                               const Intrinsics& K, const MatchParams& p) {
  (void)K;
  PairMatchJob job(a, fa, b, fb, p);
  for (;;) {
    auto r = job.step_unit();
    if (!r) return r.error();
    if (*r) return job.take();
  }
}

}  // namespace magpie::model

namespace magpie::model {

int coarse_similarity(const FrameFeatures& fa, const FrameFeatures& fb, int strongest, const MatchParams& p) {
  if (fa.kind != Descriptor::orb || fb.kind != Descriptor::orb) return 0;  // retrieval is written for ORB sets
  std::vector<int> ia, ib;
  described(fa, strongest, ia);
  described(fb, strongest, ib);
  std::vector<std::pair<int, int>> m;
  match_rows(fa.desc.data(), ia.data(), static_cast<int>(ia.size()), fb.desc.data(), ib.data(), static_cast<int>(ib.size()),
             p.ratio, p.max_hamming, m);
  return static_cast<int>(m.size());
}

}  // namespace magpie::model
