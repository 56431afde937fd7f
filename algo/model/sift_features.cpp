#include "algo/model/sift_features.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <unordered_set>

#include <Eigen/Core>
#include <opencv2/features2d.hpp>

namespace magpie::model {

Status detect_rootsift(const cv::Mat& gray, const SiftParams& p, FrameFeatures& out) {
  if (gray.empty() || gray.type() != CV_8UC1) return Error::make(Err::bad_argument, "SIFT needs an 8-bit gray frame");
  std::vector<cv::KeyPoint> kps;
  cv::Mat d;
  try {
    cv::Ptr<cv::SIFT> sift = cv::SIFT::create(p.max_features, 3, p.contrast, p.edge, 1.6);
    sift->detectAndCompute(gray, cv::noArray(), kps, d);
  } catch (const cv::Exception& e) {
    return Error::make(Err::internal, "SIFT: %s", e.what());
  }
  std::vector<int> order(kps.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return kps[static_cast<std::size_t>(a)].response > kps[static_cast<std::size_t>(b)].response;
  });
  std::unordered_set<long> taken;
  out.kind = Descriptor::rootsift;
  out.px.clear();
  out.desc.clear();
  out.has_desc.clear();
  for (int k : order) {
    const cv::KeyPoint& kp = kps[static_cast<std::size_t>(k)];
    const long key = static_cast<long>(std::lround(kp.pt.y * 2)) * 1000000L + std::lround(kp.pt.x * 2);
    if (!taken.insert(key).second) continue;
    const float* s = d.ptr<float>(k);
    double l1 = 0;
    for (int i = 0; i < kSiftBytes; ++i) l1 += std::abs(s[i]);
    l1 = std::max(l1, 1e-12);
    out.px.push_back(kp.pt);
    for (int i = 0; i < kSiftBytes; ++i)
      out.desc.push_back(static_cast<std::uint8_t>(std::min(255.0, std::round(512.0 * std::sqrt(std::abs(s[i]) / l1)))));
    out.has_desc.push_back(1);
  }
  return ok_status();
}

void rootsift_floats(const FrameFeatures& f, const std::vector<int>& index, std::vector<float>& out) {
  out.resize(index.size() * kSiftBytes);
  for (std::size_t r = 0; r < index.size(); ++r) {
    const std::uint8_t* s = f.desc.data() + static_cast<std::size_t>(index[r]) * kSiftBytes;
    float* o = out.data() + r * kSiftBytes;
    double n2 = 0;
    for (int i = 0; i < kSiftBytes; ++i) n2 += static_cast<double>(s[i]) * s[i];
    const float inv = static_cast<float>(1.0 / std::sqrt(std::max(n2, 1e-12)));
    for (int i = 0; i < kSiftBytes; ++i) o[i] = static_cast<float>(s[i]) * inv;
  }
}

long rootsift_row_range(const std::vector<float>& A, const std::vector<float>& B, float ratio, std::size_t i0,
                        std::size_t i1, std::vector<int>& col_best, std::vector<int>& col_arg, std::vector<int>& row_arg,
                        std::vector<std::uint8_t>& row_ok) {
  using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Index nb = static_cast<Eigen::Index>(B.size() / kSiftBytes), rows = static_cast<Eigen::Index>(i1 - i0);
  if (rows <= 0 || nb == 0) return 0;
  Eigen::Map<const RowMat> a(A.data() + i0 * kSiftBytes, rows, kSiftBytes), b(B.data(), nb, kSiftBytes);
  // Unit vectors: squared distance = 2 - 2 dot, so the nearest is the largest dot product and
  // the whole chunk is one matrix product.
  const RowMat dots = a * b.transpose();
  const float r2 = ratio * ratio;
  for (Eigen::Index i = 0; i < rows; ++i) {
    float d1 = 1e9f, d2 = 1e9f;
    int arg = -1;
    for (Eigen::Index j = 0; j < nb; ++j) {
      const float d = std::max(0.f, 2.f - 2.f * dots(i, j));
      if (d < d1) {
        d2 = d1;
        d1 = d;
        arg = static_cast<int>(j);
      } else if (d < d2) {
        d2 = d;
      }
      const int q = static_cast<int>(d * kSiftDistScale);
      if (q < col_best[static_cast<std::size_t>(j)]) {
        col_best[static_cast<std::size_t>(j)] = q;
        col_arg[static_cast<std::size_t>(j)] = static_cast<int>(i0 + static_cast<std::size_t>(i));
      }
    }
    row_arg[i0 + static_cast<std::size_t>(i)] = arg;
    row_ok[i0 + static_cast<std::size_t>(i)] = arg >= 0 && d1 < r2 * d2;
  }
  return static_cast<long>(rows) * static_cast<long>(nb);
}

}  // namespace magpie::model
