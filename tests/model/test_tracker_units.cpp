#include <catch2/catch.hpp>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "algo/model/pair_matcher.hpp"
#include "algo/model/tracker.hpp"

using namespace magpie;

namespace {

// A blurred noise texture: corners everywhere, and a different seed shares none of them.
cv::Mat texture(unsigned seed) {
  cv::Mat img(480, 640, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(7, 7), 1.5);
  return img;
}

// Tracks `first` (a keyframe), then `second` with the given keyframe flag; the second frame's
// features and how many of them were carried over.
std::pair<int, int> track_two(const model::TrackerParams& p, const cv::Mat& first, const cv::Mat& second, bool keyframe) {
  model::Tracker t(p, model::Intrinsics{600, 600, 320, 240});
  model::FrameFeatures a, b;
  REQUIRE(t.add_frame(first, a).ok());
  REQUIRE(a.size() > p.max_features / 2);
  REQUIRE(t.begin_frame(second, b, keyframe).ok());
  for (int units = 0;; ++units) {
    REQUIRE(units < 10000);
    auto r = t.step_unit();
    REQUIRE(r.ok());
    if (*r) break;
  }
  return {b.size(), t.tracked_last()};
}

}  // namespace

TEST_CASE("tracker: a non-keyframe gets new corners only when it lost more than nonkey_birth_lost", "[model]") {
  model::TrackerParams p;
  p.max_features = 400;
  const cv::Mat a = texture(7), other = texture(8);
  cv::Mat shifted;
  cv::warpAffine(a, shifted, cv::Matx23d(1, 0, 1.5, 0, 1, 0.5), a.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);

  SECTION("a frame that lost (nearly) every track") {
    p.nonkey_birth_lost = 0.5;
    auto [n, tracked] = track_two(p, a, other, false);
    CHECK(tracked < p.max_features / 2);
    CHECK(n - tracked > p.max_features / 2);  // refilled
    p.nonkey_birth_lost = 1.0;
    auto [n1, tracked1] = track_two(p, a, other, false);
    CHECK(tracked1 == tracked);
    CHECK(n1 == tracked1);  // not refilled: only a keyframe is
    auto [nk, trackedk] = track_two(p, a, other, true);
    CHECK(trackedk == tracked);
    CHECK(nk - trackedk > p.max_features / 2);
  }
  SECTION("a frame that kept its tracks gets no corners either way") {
    p.nonkey_birth_lost = 0.5;
    auto [n, tracked] = track_two(p, a, shifted, false);
    CHECK(tracked > p.max_features / 2);
    CHECK(n == tracked);
  }
}

namespace {

// Correspondences of random points 0.5-2 m in front of two cameras 10 cm apart (the second
// turned 3 degrees), each a projection of a true point, `outliers` of every 10 moved anywhere.
void two_views(int n, int outliers, std::vector<cv::Point2f>& a, std::vector<cv::Point2f>& b, std::vector<int>& truth) {
  cv::RNG rng(11);
  const cv::Matx33d R(std::cos(0.05), 0, std::sin(0.05), 0, 1, 0, -std::sin(0.05), 0, std::cos(0.05));
  const cv::Vec3d t(-0.1, 0.01, 0);
  auto project = [](const cv::Vec3d& X) { return cv::Point2f(static_cast<float>(600 * X[0] / X[2] + 320), static_cast<float>(600 * X[1] / X[2] + 240)); };
  for (int i = 0; i < n; ++i) {
    const double z = rng.uniform(0.5, 2.0);
    const cv::Vec3d X(rng.uniform(-0.5, 0.5) * z, rng.uniform(-0.4, 0.4) * z, z);
    a.push_back(project(X));
    const bool bad = i % 10 < outliers;
    b.push_back(bad ? cv::Point2f(rng.uniform(0.f, 640.f), rng.uniform(0.f, 480.f)) : project(R * X + t));
    truth.push_back(!bad);
  }
}

}  // namespace

TEST_CASE("tracker: the epipolar RANSAC runs in bounded units and finds the inliers", "[model]") {
  const int n = 384;
  for (int outliers : {0, 3, 6}) {
    std::vector<cv::Point2f> a, b;
    std::vector<int> truth;
    two_views(n, outliers, a, b, truth);
    model::EpipolarRansac r;
    r.start(a, b, 1.5, 100, 1000);
    int units = 0;
    long before = 0;
    while (!r.step()) {
      ++units;
      REQUIRE(r.iterations() - before <= 100);  // each unit within its bound
      before = r.iterations();
      REQUIRE(units < 20);
    }
    REQUIRE(r.has_model());
    CHECK(r.iterations() <= 1000);
    int true_in = 0, kept_true = 0, kept_false = 0;
    for (int i = 0; i < n; ++i) {
      const bool in = model::epipolar_error2(r.model(), a[static_cast<std::size_t>(i)], b[static_cast<std::size_t>(i)]) <= 1.5 * 1.5;
      true_in += truth[static_cast<std::size_t>(i)];
      kept_true += in && truth[static_cast<std::size_t>(i)];
      kept_false += in && !truth[static_cast<std::size_t>(i)];
    }
    INFO(outliers << "/10 outliers: " << r.units() << " units, " << r.iterations() << " hypotheses");
    CHECK(kept_true >= true_in * 95 / 100);
    CHECK(kept_false <= (n - true_in) / 10);
    if (outliers == 0) CHECK(r.units() == 1);  // confident at once
    if (outliers == 6) CHECK(r.units() > 1);   // 40 % inliers need more than one unit
  }
}
