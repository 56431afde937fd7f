// The paper's §5 model: oriented points -> a thin surface voxel model (level A) and a
// volumetric model (the inside filled, the desk closing the unseen bottom) with mass
// properties. All memory comes from the caller's arena.
#pragma once
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <type_traits>

#include <Eigen/Core>

#include "algo/core/arena.hpp"
#include "algo/core/geometry.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::grasp {

struct Voxel {
  Eigen::Vector3f p;  // mean of the voxel's points [m]
  Eigen::Vector3f n;  // unit outward normal (robust mean)
  std::int32_t ix, iy, iz;
  std::int32_t points;
};

struct VoxelParams {
  double voxel = 0.005;    // edge [m]
  int min_points = 2;      // a voxel needs this many points ("several"; 2 rejects lone outliers)
  // The desk closes a column only under a voxel of at least this many points. Under a stray
  // pair of points standing off a face it builds a solid wall down to the desk: in the built-in
  // box's mission (seed 10) two points 5 mm off its side, 14 mm under its top, closed the
  // finger's way for every grasp. 0: every voxel closes its column. The mission's dense
  // reconstructions (a median of 12-16 points a voxel) use 4; models sampled as sparsely as
  // the tests' true-mesh samples hold 2-3 points in many surface voxels, whose columns 4 would
  // leave open (the box's filled volume and inertia off by 24 %).
  int min_closing_points = 0;
  double table_z = 0.0;    // desk top [m]; points more than a voxel below it are ignored
  double density = 500.0;  // [kg/m^3] when mass <= 0 (between foam and water: household goods)
  double mass = 0.0;       // [kg] given mass overrides density
};

// Cell states of the dense grid (a surface cell holds its voxel index >= 0).
inline constexpr std::int32_t kOutside = -1;
inline constexpr std::int32_t kInterior = -2;

struct MassProperties {
  double volume = 0;          // [m^3]
  double mass = 0;            // [kg]
  Vec3 com = Vec3::Zero();    // [m]
  Mat3 inertia = Mat3::Zero();  // about com [kg m^2]
};

struct VoxelModel {
  double h = 0;
  double table_z = 0;
  Vec3 origin = Vec3::Zero();  // corner of cell (0,0,0); its z is table_z
  int nx = 0, ny = 0, nz = 0;
  std::span<std::int32_t> cells;  // nx*ny*nz: voxel index, kOutside or kInterior
  std::span<Voxel> voxels;        // level A, thin surface
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();  // bounds of the voxel centres
  MassProperties mass;

  bool inside_grid(int x, int y, int z) const { return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz; }
  std::int32_t at(int x, int y, int z) const {
    return inside_grid(x, y, z) ? cells[(static_cast<std::size_t>(z) * ny + y) * nx + x] : kOutside;
  }
  Eigen::Vector3i cell_of(const Vec3& p) const {
    const Vec3 q = (p - origin) / h;
    return {floor_int(q.x()), floor_int(q.y()), floor_int(q.z())};
  }
  // static_cast<int>(std::floor(v)) where that is defined (|v| < 2^31), in fewer instructions
  // than std::floor without SSE4.1; beyond (and NaN), a cell index outside every grid.
  static int floor_int(double v) {
    if (!(v > -2147483648.0 && v < 2147483647.0)) return v > 0 ? 2147483647 : -2147483647 - 1;
    const int i = static_cast<int>(v);
    return i - (v < static_cast<double>(i));
  }
  bool solid(const Vec3& p) const {
    const Eigen::Vector3i c = cell_of(p);
    return at(c.x(), c.y(), c.z()) != kOutside;
  }
};

// Counts of solid cells (not kOutside) over boxes of the grid in constant time, a 3-D
// summed-area table: sum[(z (ny + 1) + y) (nx + 1) + x] = the solid cells with cell indices below
// (x, y, z). all_solid() says whether every cell of a box is solid; cells beyond the grid are
// outside, so a box reaching past it is not.
struct SolidCount {
  std::span<std::int32_t> sum;
  int nx = 0, ny = 0, nz = 0;

  static std::size_t size(const VoxelModel& m) {
    return static_cast<std::size_t>(m.nx + 1) * (m.ny + 1) * (m.nz + 1);
  }
  void build(const VoxelModel& m, std::span<std::int32_t> mem);  // mem: size(m) entries
  bool all_solid(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const {  // inclusive cell box
    if (lo.x() < 0 || lo.y() < 0 || lo.z() < 0 || hi.x() >= nx || hi.y() >= ny || hi.z() >= nz) return false;
    const int x0 = lo.x(), y0 = lo.y(), z0 = lo.z(), x1 = hi.x() + 1, y1 = hi.y() + 1, z1 = hi.z() + 1;
    auto at = [&](int x, int y, int z) {
      return static_cast<std::int64_t>(sum[(static_cast<std::size_t>(z) * (ny + 1) + y) * (nx + 1) + x]);
    };
    const std::int64_t n = at(x1, y1, z1) - at(x0, y1, z1) - at(x1, y0, z1) - at(x1, y1, z0) + at(x0, y0, z1) +
                           at(x0, y1, z0) + at(x1, y0, z0) - at(x0, y0, z0);
    return n == static_cast<std::int64_t>(x1 - x0) * (y1 - y0) * (z1 - z0);
  }
};

// Arena memory for arrays written before they are read (working arrays, the candidate store):
// default-initialised, so not zeroed as Arena::alloc_array zeroes (megabytes per plan cleared
// for nothing on the larger models).
template <class T>
Result<std::span<T>> uninit_array(Arena& arena, std::size_t n) {
  static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destructed");
  auto r = arena.allocate(n * sizeof(T), alignof(T));
  if (!r) return r.error();
  T* p = static_cast<T*>(*r);
  std::uninitialized_default_construct_n(p, n);  // no stores for these types
  return std::span<T>(p, n);
}

// Bad input (empty, NaN, zero normals, nothing above the desk) -> bad_argument / corrupt_data;
// a grid or point count over the arena -> pool_exhausted naming the arena.
Result<VoxelModel> build_voxel_model(std::span<const pc::OrientedPoint> points, const VoxelParams& params,
                                     Arena& arena);

}  // namespace magpie::grasp
