#include "algo/grasp/voxel_model.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::grasp {
namespace {

constexpr std::int32_t kUnknown = -3;  // not yet classified during the fill
constexpr std::int32_t kClosed = -4;   // below the lowest surface voxel of its column

struct Accum {
  float sp[3];
  float sn[3];
  float rn[3];  // second pass: normals agreeing with the first mean
  std::int32_t count;
  std::int32_t cell;
};

bool finite(const pc::OrientedPoint& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.nx) &&
         std::isfinite(p.ny) && std::isfinite(p.nz);
}

// Marks everything reachable from the open grid faces (sides and top; the bottom face is the
// desk) through non-surface cells as outside; the rest is inside.
Status flood_outside(VoxelModel& m, Arena& arena) {
  const std::size_t n = m.cells.size();
  auto q = uninit_array<std::int32_t>(arena, n);
  if (!q) return q.error();
  std::size_t head = 0, tail = 0;
  auto push = [&](int x, int y, int z) {
    const std::size_t i = (static_cast<std::size_t>(z) * m.ny + y) * m.nx + x;
    if (m.cells[i] != kUnknown) return;
    m.cells[i] = kOutside;
    (*q)[tail++] = static_cast<std::int32_t>(i);
  };
  for (int z = 0; z < m.nz; ++z)
    for (int y = 0; y < m.ny; ++y)
      for (int x = 0; x < m.nx; ++x)
        if (x == 0 || y == 0 || x == m.nx - 1 || y == m.ny - 1 || z == m.nz - 1) push(x, y, z);
  while (head < tail) {
    const std::int32_t i = (*q)[head++];
    const int x = i % m.nx, y = (i / m.nx) % m.ny, z = i / (m.nx * m.ny);
    if (x > 0) push(x - 1, y, z);
    if (x + 1 < m.nx) push(x + 1, y, z);
    if (y > 0) push(x, y - 1, z);
    if (y + 1 < m.ny) push(x, y + 1, z);
    if (z > 0) push(x, y, z - 1);
    if (z + 1 < m.nz) push(x, y, z + 1);
  }
  for (auto& c : m.cells)
    if (c == kUnknown || c == kClosed) c = kInterior;
  return ok_status();
}

void mass_properties(VoxelModel& m, const VoxelParams& prm) {
  std::size_t n = 0;
  Vec3 sum = Vec3::Zero();
  Mat3 second = Mat3::Zero();
  for (int z = 0; z < m.nz; ++z)
    for (int y = 0; y < m.ny; ++y)
      for (int x = 0; x < m.nx; ++x) {
        if (m.at(x, y, z) == kOutside) continue;
        const Vec3 c = m.origin + m.h * Vec3(x + 0.5, y + 0.5, z + 0.5);
        ++n;
        sum += c;
        second += c * c.transpose();
      }
  const double cell_v = m.h * m.h * m.h;
  MassProperties& mp = m.mass;
  mp.volume = static_cast<double>(n) * cell_v;
  mp.mass = prm.mass > 0 ? prm.mass : prm.density * mp.volume;
  if (n == 0) return;
  mp.com = sum / static_cast<double>(n);
  // Covariance of the cell centres plus each cube's own inertia (h^2/6 per axis pair).
  const Mat3 cov = second / static_cast<double>(n) - mp.com * mp.com.transpose();
  const double self = m.h * m.h / 12.0;
  const Mat3 c = cov + self * Mat3::Identity();
  mp.inertia = mp.mass * (c.trace() * Mat3::Identity() - c);
}

}  // namespace

Result<VoxelModel> build_voxel_model(std::span<const pc::OrientedPoint> pts, const VoxelParams& prm, Arena& arena) {
  if (pts.empty()) return Error::make(Err::bad_argument, "model has no points");
  if (!(prm.voxel >= 0.0005 && prm.voxel <= 0.05))
    return Error::make(Err::out_of_range, "voxel size %.4f m outside [0.0005, 0.05]", prm.voxel);
  const double h = prm.voxel;
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  std::size_t used = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto& p = pts[i];
    if (!finite(p)) return Error::make(Err::corrupt_data, "point %zu has a NaN or infinite value", i);
    const double nn = double(p.nx) * p.nx + double(p.ny) * p.ny + double(p.nz) * p.nz;
    if (nn < 1e-6) return Error::make(Err::corrupt_data, "point %zu has a zero normal", i);
    if (p.z < prm.table_z - h) continue;
    const Vec3 v(p.x, p.y, p.z);
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
    ++used;
  }
  if (used == 0) return Error::make(Err::bad_argument, "no points above the desk (table_z %.3f)", prm.table_z);

  VoxelModel m;
  m.h = h;
  m.table_z = prm.table_z;
  m.origin = Vec3(lo.x() - h, lo.y() - h, prm.table_z);
  m.nx = static_cast<int>(std::ceil((hi.x() - m.origin.x()) / h)) + 2;
  m.ny = static_cast<int>(std::ceil((hi.y() - m.origin.y()) / h)) + 2;
  m.nz = static_cast<int>(std::ceil((std::max(hi.z(), prm.table_z) - m.origin.z()) / h)) + 2;
  const double ncells = double(m.nx) * m.ny * m.nz;
  if (ncells > 64e6)
    return Error::make(Err::pool_exhausted, "arena '%s': a %dx%dx%d grid is too large", arena.name(), m.nx, m.ny,
                       m.nz);
  auto cells = uninit_array<std::int32_t>(arena, static_cast<std::size_t>(ncells));  // filled below
  if (!cells) return cells.error();
  m.cells = *cells;
  std::fill(m.cells.begin(), m.cells.end(), kUnknown);

  // Upper bound on the voxel count: one per used point or per cell.
  const std::size_t max_vox = std::min(used, m.cells.size());
  auto vox = uninit_array<Voxel>(arena, max_vox);
  if (!vox) return vox.error();
  const std::size_t scratch = arena.mark();
  auto acc = uninit_array<Accum>(arena, max_vox);
  if (!acc) return acc.error();
  // Pass 1's cell (or -1) and normal scale per point, for pass 2 (the same values again).
  auto point_cell = uninit_array<std::int32_t>(arena, pts.size());
  if (!point_cell) return point_cell.error();
  auto point_inv = uninit_array<float>(arena, pts.size());
  if (!point_inv) return point_inv.error();

  // Pass 1: accumulate positions and normals per cell; the cell array maps cell -> accumulator.
  std::size_t nacc = 0;
  auto cell_index = [&](const pc::OrientedPoint& p) -> std::int64_t {
    const Eigen::Vector3i c = m.cell_of(Vec3(p.x, p.y, std::max<double>(p.z, prm.table_z)));
    if (!m.inside_grid(c.x(), c.y(), c.z())) return -1;
    return (static_cast<std::int64_t>(c.z()) * m.ny + c.y()) * m.nx + c.x();
  };
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const auto& p = pts[k];
    (*point_cell)[k] = -1;
    if (p.z < prm.table_z - h) continue;
    const std::int64_t ci = cell_index(p);
    if (ci < 0) continue;
    (*point_cell)[k] = static_cast<std::int32_t>(ci);
    std::int32_t& slot = m.cells[static_cast<std::size_t>(ci)];
    if (slot == kUnknown) {
      slot = static_cast<std::int32_t>(nacc);
      (*acc)[nacc] = Accum{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0, static_cast<std::int32_t>(ci)};
      ++nacc;
    }
    Accum& a = (*acc)[static_cast<std::size_t>(slot)];
    const float inv = 1.0f / std::sqrt(p.nx * p.nx + p.ny * p.ny + p.nz * p.nz);
    (*point_inv)[k] = inv;
    a.sp[0] += p.x, a.sp[1] += p.y, a.sp[2] += p.z;
    a.sn[0] += p.nx * inv, a.sn[1] += p.ny * inv, a.sn[2] += p.nz * inv;
    ++a.count;
  }
  // Pass 2: a flipped normal disagrees with its cell's mean; average only the agreeing ones.
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const std::int32_t ci = (*point_cell)[k];
    if (ci < 0) continue;
    const auto& p = pts[k];
    Accum& a = (*acc)[static_cast<std::size_t>(m.cells[static_cast<std::size_t>(ci)])];
    const float inv = (*point_inv)[k];
    const float d = (p.nx * a.sn[0] + p.ny * a.sn[1] + p.nz * a.sn[2]) * inv;
    if (d > 0) a.rn[0] += p.nx * inv, a.rn[1] += p.ny * inv, a.rn[2] += p.nz * inv;
  }
  std::size_t nvox = 0;
  for (std::size_t i = 0; i < nacc; ++i) {
    const Accum& a = (*acc)[i];
    const Eigen::Vector3f n(a.rn[0], a.rn[1], a.rn[2]);
    if (a.count < prm.min_points || n.norm() < 1e-6f) {
      m.cells[static_cast<std::size_t>(a.cell)] = kUnknown;
      continue;
    }
    const int ix = a.cell % m.nx, iy = (a.cell / m.nx) % m.ny, iz = a.cell / (m.nx * m.ny);
    const float inv = 1.0f / static_cast<float>(a.count);
    (*vox)[nvox] = Voxel{Eigen::Vector3f(a.sp[0] * inv, a.sp[1] * inv, a.sp[2] * inv), n.normalized(), ix, iy, iz,
                         a.count};
    m.cells[static_cast<std::size_t>(a.cell)] = static_cast<std::int32_t>(nvox);
    ++nvox;
  }
  arena.rewind(scratch);
  if (nvox == 0)
    return Error::make(Err::bad_argument, "no voxel holds %d points at %.1f mm: too sparse", prm.min_points,
                       h * 1000);
  m.voxels = vox->subspan(0, nvox);
  m.lo = Vec3::Constant(1e300);
  m.hi = Vec3::Constant(-1e300);
  for (const Voxel& v : m.voxels) {
    m.lo = m.lo.cwiseMin(v.p.cast<double>());
    m.hi = m.hi.cwiseMax(v.p.cast<double>());
  }

  // The desk closes the unseen bottom: under the lowest surface voxel of each column (of those
  // holding min_closing_points) is solid.
  for (int y = 0; y < m.ny; ++y)
    for (int x = 0; x < m.nx; ++x) {
      int lowest = -1;
      for (int z = 0; z < m.nz && lowest < 0; ++z) {
        const std::int32_t v = m.at(x, y, z);
        if (v >= 0 && m.voxels[static_cast<std::size_t>(v)].points >= prm.min_closing_points) lowest = z;
      }
      for (int z = 0; z < lowest; ++z) m.cells[(static_cast<std::size_t>(z) * m.ny + y) * m.nx + x] = kClosed;
    }
  const std::size_t fill_mark = arena.mark();
  MAGPIE_TRY(flood_outside(m, arena));
  arena.rewind(fill_mark);
  mass_properties(m, prm);
  return m;
}

void SolidCount::build(const VoxelModel& m, std::span<std::int32_t> mem) {
  sum = mem;
  nx = m.nx, ny = m.ny, nz = m.nz;
  const std::size_t sx = 1, sy = static_cast<std::size_t>(nx) + 1, sz = sy * (ny + 1);
  std::fill(sum.begin(), sum.end(), 0);  // the planes x = 0, y = 0, z = 0 count nothing
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y) {
      const std::int32_t* cells = m.cells.data() + (static_cast<std::size_t>(z) * ny + y) * nx;
      std::int32_t* out = sum.data() + (z + 1) * sz + (y + 1) * sy + 1;
      for (int x = 0; x < nx; ++x, ++out)
        *out = (cells[x] != kOutside) + out[-sx] + out[-sy] + out[-sz] - out[-sx - sy] - out[-sx - sz] -
               out[-sy - sz] + out[-sx - sy - sz];
    }
}

}  // namespace magpie::grasp
