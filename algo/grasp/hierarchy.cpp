#include "algo/grasp/hierarchy.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::grasp {
namespace {

struct Keyed {
  std::uint64_t c_key, b_key;
  std::int32_t a;
};

std::uint64_t pack(int x, int y, int z) {
  return (static_cast<std::uint64_t>(z) << 42) | (static_cast<std::uint64_t>(y) << 21) | static_cast<std::uint64_t>(x);
}

// Summarises the A voxels order[first, first+count) (or their B-cell normals for C cells).
void summarise(const VoxelModel& m, std::span<const std::int32_t> members, float cos_sim, Cell& cell) {
  Eigen::Vector3f sum_p = Eigen::Vector3f::Zero(), sum_n = Eigen::Vector3f::Zero();
  for (std::int32_t a : members) {
    sum_p += m.voxels[a].p;
    sum_n += m.voxels[a].n;
  }
  cell.centre = sum_p / static_cast<float>(members.size());
  Eigen::Vector3f mean = sum_n.norm() > 1e-6f ? sum_n.normalized() : m.voxels[members[0]].n;
  // Refine the normal over the similar members only, then count them.
  Eigen::Vector3f sim = Eigen::Vector3f::Zero();
  for (std::int32_t a : members)
    if (m.voxels[a].n.dot(mean) >= cos_sim) sim += m.voxels[a].n;
  if (sim.norm() > 1e-6f) mean = sim.normalized();
  cell.normal = mean;
  cell.similar = 0;
  float min_cos = 1, r = 0;
  for (std::int32_t a : members) {
    const float d = m.voxels[a].n.dot(mean);
    cell.similar += d >= cos_sim;
    min_cos = std::min(min_cos, d);
    r = std::max(r, (m.voxels[a].p - cell.centre).norm());
  }
  cell.cone = std::acos(std::clamp(min_cos, -1.0f, 1.0f));
  cell.radius = r;
}

}  // namespace

Result<Hierarchy> build_hierarchy(const VoxelModel& m, const HierarchyParams& p, Arena& arena) {
  if (p.w < 2 || p.w > 8) return Error::make(Err::out_of_range, "hierarchy ratio w=%d outside [2, 8]", p.w);
  const std::size_t n = m.voxels.size();
  const float cos_sim = static_cast<float>(std::cos(deg2rad(p.angle_deg)));
  Hierarchy h;
  auto order = arena.alloc_array<std::int32_t>(n);
  if (!order) return order.error();
  h.order = *order;

  auto keyed = arena.alloc_array<Keyed>(n);
  if (!keyed) return keyed.error();
  const int w = p.w, w2 = p.w * p.w;
  for (std::size_t i = 0; i < n; ++i) {
    const Voxel& v = m.voxels[i];
    (*keyed)[i] = {pack(v.ix / w2, v.iy / w2, v.iz / w2), pack(v.ix / w, v.iy / w, v.iz / w),
                   static_cast<std::int32_t>(i)};
  }
  std::sort(keyed->begin(), keyed->end(), [](const Keyed& a, const Keyed& b) {
    return a.c_key != b.c_key ? a.c_key < b.c_key : (a.b_key != b.b_key ? a.b_key < b.b_key : a.a < b.a);
  });
  std::size_t nb = 0, nc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    h.order[i] = (*keyed)[i].a;
    nb += i == 0 || (*keyed)[i].b_key != (*keyed)[i - 1].b_key;
    nc += i == 0 || (*keyed)[i].c_key != (*keyed)[i - 1].c_key;
  }
  auto bounds_b = arena.alloc_array<std::int32_t>(nb + 1);
  if (!bounds_b) return bounds_b.error();
  auto c_of_b = arena.alloc_array<std::int32_t>(nb);
  if (!c_of_b) return c_of_b.error();
  {
    std::size_t bi = 0, ci = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const bool new_c = i == 0 || (*keyed)[i].c_key != (*keyed)[i - 1].c_key;
      const bool new_b = i == 0 || (*keyed)[i].b_key != (*keyed)[i - 1].b_key;
      if (new_c && i > 0) ++ci;
      if (new_b) {
        (*bounds_b)[bi] = static_cast<std::int32_t>(i);
        (*c_of_b)[bi] = static_cast<std::int32_t>(ci);
        ++bi;
      }
    }
    (*bounds_b)[nb] = static_cast<std::int32_t>(n);
  }
  auto bcells = arena.alloc_array<Cell>(nb);
  if (!bcells) return bcells.error();
  auto ccells = arena.alloc_array<Cell>(nc);
  if (!ccells) return ccells.error();
  h.b = *bcells;
  h.c = *ccells;
  for (std::size_t bi = 0; bi < nb; ++bi) {
    Cell& cell = h.b[bi];
    cell.first = cell.a_first = (*bounds_b)[bi];
    cell.count = cell.a_count = (*bounds_b)[bi + 1] - (*bounds_b)[bi];
    summarise(m, h.order.subspan(cell.first, cell.count), cos_sim, cell);
    cell.kept = cell.similar >= p.min_similar_b;
    h.kept_b += cell.kept;
  }
  for (std::size_t bi = 0; bi < nb;) {
    std::size_t bj = bi;
    while (bj < nb && (*c_of_b)[bj] == (*c_of_b)[bi]) ++bj;
    Cell& cell = h.c[(*c_of_b)[bi]];
    cell.first = static_cast<std::int32_t>(bi);
    cell.count = static_cast<std::int32_t>(bj - bi);
    cell.a_first = h.b[bi].a_first;
    cell.a_count = h.b[bj - 1].a_first + h.b[bj - 1].a_count - cell.a_first;
    summarise(m, h.order.subspan(cell.a_first, cell.a_count), cos_sim, cell);
    // C keeps when enough of its KEPT B cells agree with its normal.
    int similar_b = 0;
    for (std::size_t k = bi; k < bj; ++k) similar_b += h.b[k].kept && h.b[k].normal.dot(cell.normal) >= cos_sim;
    cell.similar = similar_b;
    cell.kept = similar_b >= p.min_similar_c;
    h.kept_c += cell.kept;
    bi = bj;
  }
  for (std::span<float>* dst : {&h.c_x, &h.c_y, &h.c_z, &h.c_r}) {
    auto a = arena.alloc_array<float>(nc);
    if (!a) return a.error();
    *dst = *a;
  }
  for (std::size_t i = 0; i < nc; ++i) {
    h.c_x[i] = h.c[i].centre.x(), h.c_y[i] = h.c[i].centre.y(), h.c_z[i] = h.c[i].centre.z();
    h.c_r[i] = h.c[i].radius;
  }
  // The sort keys stay allocated below the cells (24 B per voxel): rewinding would free the cells.
  return h;
}

}  // namespace magpie::grasp
