// Volume, centre of mass and inertia of a closed triangle mesh by the divergence theorem:
// the solid is the signed sum of tetrahedra (origin, a, b, c) over all faces, so the result
// is exact for any closed, consistently wound mesh, convex or not.
#pragma once
#include <Eigen/Core>

#include "algo/mesh/mesh.hpp"

namespace magpie::mesh {

inline constexpr double kDefaultDensity = 600.0;  // kg/m^3 (issue 3 default)

struct MassProperties {
  double volume = 0;             // [m^3]
  double mass = 0;               // [kg]
  Eigen::Vector3d com{0, 0, 0};  // centre of mass, mesh frame [m]
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about com, mesh axes [kg m^2]
};

// A mesh wound inside-out (negative volume) is measured with its winding flipped; a mesh
// with no enclosed volume (open sheet, degenerate) gives Err::corrupt_data.
Result<MassProperties> mass_properties_from_density(const Mesh& m, double density = kDefaultDensity);
Result<MassProperties> mass_properties_from_mass(const Mesh& m, double mass);

}  // namespace magpie::mesh
