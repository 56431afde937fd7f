#include "algo/mesh/mass_properties.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::mesh {
namespace {

// Unit-density volume, first moment and second moment (integral of x x^T) of the solid.
struct Moments {
  double volume = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
};

Moments integrate(const Mesh& m) {
  // Second moment of the canonical tetrahedron (0, e1, e2, e3) scaled by det: for a tet with
  // edge matrix A = [a b c], integral of x x^T = det(A) * A C A^T with C = (I + 11^T) / 120.
  Eigen::Matrix3d C;
  C << 2, 1, 1, 1, 2, 1, 1, 1, 2;
  C /= 120.0;
  Moments mo;
  // Shift by a reference point inside the bounds so tetrahedra stay small (less cancellation).
  const Aabb b = bounds(m);
  const Eigen::Vector3d ref = b.centre().cast<double>();
  for (const auto& f : m.faces) {
    Eigen::Matrix3d A;
    A.col(0) = m.vertices[f[0]].cast<double>() - ref;
    A.col(1) = m.vertices[f[1]].cast<double>() - ref;
    A.col(2) = m.vertices[f[2]].cast<double>() - ref;
    const double det = A.determinant();
    mo.volume += det / 6.0;
    mo.first += det / 24.0 * (A.col(0) + A.col(1) + A.col(2));
    mo.second += det * (A * C * A.transpose());
  }
  // Back to the mesh frame: x = ref + y.
  mo.second += mo.first * ref.transpose() + ref * mo.first.transpose() + mo.volume * ref * ref.transpose();
  mo.first += mo.volume * ref;
  return mo;
}

Result<MassProperties> finish(const Mesh& m, double density, double mass, bool by_mass) {
  if (m.faces.empty()) return Error::make(Err::corrupt_data, "mesh '%s' has no faces", m.name.c_str());
  Moments mo = integrate(m);
  if (mo.volume < 0) {  // inside-out winding: every term flips sign
    mo.volume = -mo.volume;
    mo.first = -mo.first;
    mo.second = -mo.second;
  }
  const Eigen::Vector3d size = bounds(m).size().cast<double>();
  const double box_volume = size.x() * size.y() * size.z();
  if (!(mo.volume > 1e-9 * std::max(box_volume, 1e-12)) || !std::isfinite(mo.volume))
    return Error::make(Err::corrupt_data, "mesh '%s' encloses no volume (open or degenerate)", m.name.c_str());
  if (by_mass) density = mass / mo.volume;
  if (!(density > 0)) return Error::make(Err::bad_argument, "mass properties need a positive density or mass");
  MassProperties mp;
  mp.volume = mo.volume;
  mp.mass = density * mo.volume;
  mp.com = mo.first / mo.volume;
  // Second moment about the centre of mass, then I = tr(S) 1 - S.
  const Eigen::Matrix3d S = density * (mo.second - mo.volume * mp.com * mp.com.transpose());
  mp.inertia = S.trace() * Eigen::Matrix3d::Identity() - S;
  return mp;
}

}  // namespace

Result<MassProperties> mass_properties_from_density(const Mesh& m, double density) {
  return finish(m, density, 0, false);
}

Result<MassProperties> mass_properties_from_mass(const Mesh& m, double mass) {
  if (!(mass > 0)) return Error::make(Err::bad_argument, "mass must be positive");
  return finish(m, 0, mass, true);
}

}  // namespace magpie::mesh
