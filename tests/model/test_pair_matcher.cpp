#include <catch2/catch.hpp>

#include <bit>
#include <cstring>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "algo/model/pair_matcher.hpp"

using namespace magpie;

namespace {

// Two frames of `n` described features (no shared chains): b holds a's descriptors with a few
// bits flipped, moved by a constant image shift (so a fundamental matrix explains them), plus
// unrelated ones; some of a's features have no partner.
void make_frames(int n, unsigned seed, model::FrameFeatures& a, model::FrameFeatures& b) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255), bit(0, 8 * model::kDescBytes - 1);
  std::uniform_real_distribution<float> x(40.f, 600.f), y(40.f, 440.f);
  for (int i = 0; i < n; ++i) {
    a.px.emplace_back(x(rng), y(rng));
    a.chain.push_back(i);
    a.has_desc.push_back(1);
    for (int k = 0; k < model::kDescBytes; ++k) a.desc.push_back(static_cast<std::uint8_t>(byte(rng)));
  }
  for (int i = 0; i < n; ++i) {
    b.chain.push_back(100000 + i);
    b.has_desc.push_back(1);
    const bool partner = i % 5 != 4;
    for (int k = 0; k < model::kDescBytes; ++k)
      b.desc.push_back(partner ? a.desc[static_cast<std::size_t>(i * model::kDescBytes + k)] : static_cast<std::uint8_t>(byte(rng)));
    if (partner) {
      b.px.push_back(a.px[static_cast<std::size_t>(i)] + cv::Point2f(7.5f, 0.f));
      for (int f = i % 13; f > 0; --f) b.desc[static_cast<std::size_t>(i * model::kDescBytes + bit(rng) / 8)] ^= static_cast<std::uint8_t>(1u << (f % 8));
    } else {
      b.px.emplace_back(x(rng), y(rng));
    }
  }
}

int hamming(const model::FrameFeatures& a, int i, const model::FrameFeatures& b, int j) {
  int d = 0;
  for (int k = 0; k < model::kDescBytes; ++k)
    d += std::popcount(static_cast<unsigned>(a.desc[static_cast<std::size_t>(i * model::kDescBytes + k)] ^
                                             b.desc[static_cast<std::size_t>(j * model::kDescBytes + k)]));
  return d;
}

// The ratio test and the mutual check written out plainly, one distance at a time.
int oracle_putative(const model::FrameFeatures& a, const model::FrameFeatures& b, const model::MatchParams& p) {
  const int na = a.size(), nb = b.size();
  std::vector<int> col_best(static_cast<std::size_t>(nb), 1 << 30), col_arg(static_cast<std::size_t>(nb), -1);
  std::vector<std::pair<int, bool>> row(static_cast<std::size_t>(na));
  for (int i = 0; i < na; ++i) {
    int b1 = 1 << 20, b2 = 1 << 20, arg = -1;
    for (int j = 0; j < nb; ++j) {
      const int d = hamming(a, i, b, j);
      if (d < b1) b2 = b1, b1 = d, arg = j;
      else if (d < b2) b2 = d;
      if (d < col_best[static_cast<std::size_t>(j)]) col_best[static_cast<std::size_t>(j)] = d, col_arg[static_cast<std::size_t>(j)] = i;
    }
    row[static_cast<std::size_t>(i)] = {arg, arg >= 0 && b1 <= p.max_hamming && b1 < p.ratio * b2};
  }
  int n = 0;
  for (int i = 0; i < na; ++i)
    n += row[static_cast<std::size_t>(i)].second && col_arg[static_cast<std::size_t>(row[static_cast<std::size_t>(i)].first)] == i;
  return n;
}

}  // namespace

TEST_CASE("descriptor matching four rows at a time finds what one row at a time finds", "[model][pair_matcher]") {
  // Row counts that are and are not multiples of four, in units that split the blocks.
  for (const int n : {203, 256}) {
    for (const int chunk : {7, 192}) {
      model::FrameFeatures a, b;
      make_frames(n, 11u + static_cast<unsigned>(n), a, b);
      model::MatchParams p;
      p.chunk_rows = chunk;
      auto r = model::match_pair(0, a, 1, b, model::Intrinsics{500, 500, 320, 240}, p);
      REQUIRE(r);
      const int want = oracle_putative(a, b, p);
      INFO(n << " features, " << chunk << " rows per unit: " << r->putative << " putative, oracle " << want);
      CHECK(want > n / 2);
      CHECK(r->putative == want);
      // The partners are moved by one shift: the RANSAC keeps the true matches.
      std::set<std::pair<int, int>> got(r->feats.begin(), r->feats.end());
      int true_kept = 0;
      for (int i = 0; i < n; ++i) true_kept += got.count({i, i}) > 0;
      CHECK(true_kept >= want * 9 / 10);
    }
  }
}
