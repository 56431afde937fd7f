// Integer grid cells packed into one 64-bit key (21 bits per axis, a set top bit so no key is
// 0), a hash that spreads neighbouring cells over an open-addressing table, and the cell's
// coordinates back from its key. Shared by the layer check and the normal pass.
#pragma once
#include <cmath>
#include <cstdint>

#include "algo/core/geometry.hpp"

namespace magpie::model::cells {

constexpr std::uint64_t kAxisMask = 0x1fffff;    // 21 bits per axis: 4 km of 2 mm cells
constexpr std::uint64_t kOccupied = 1ull << 63;  // keys of real cells are never 0

inline std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
  return kOccupied | ((static_cast<std::uint64_t>(x) & kAxisMask) << 42) |
         ((static_cast<std::uint64_t>(y) & kAxisMask) << 21) | (static_cast<std::uint64_t>(z) & kAxisMask);
}

inline std::uint64_t key_of(const Vec3& x, double cell) {
  return pack(static_cast<std::int64_t>(std::floor(x.x() / cell)), static_cast<std::int64_t>(std::floor(x.y() / cell)),
              static_cast<std::int64_t>(std::floor(x.z() / cell)));
}

inline std::uint64_t hash(std::uint64_t k) {  // splitmix64's finaliser: neighbouring cells spread out
  k ^= k >> 30;
  k *= 0xbf58476d1ce4e5b9ull;
  k ^= k >> 27;
  k *= 0x94d049bb133111ebull;
  return k ^ (k >> 31);
}

// The cell's integer coordinates back from its key (sign-extended 21-bit fields).
inline void unpack(std::uint64_t key, std::int64_t& cx, std::int64_t& cy, std::int64_t& cz) {
  auto field = [&](int shift) {
    const std::int64_t v = static_cast<std::int64_t>((key >> shift) & kAxisMask);
    return v >= (1 << 20) ? v - (1 << 21) : v;
  };
  cx = field(42), cy = field(21), cz = field(0);
}

}  // namespace magpie::model::cells
