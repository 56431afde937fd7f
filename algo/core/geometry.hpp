// Geometry vocabulary shared by every module: Eigen fixed-size types only.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

namespace magpie {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Pose3 = Eigen::Isometry3d;  // maps points of the child frame into the parent frame

constexpr double kPi = 3.14159265358979323846;
constexpr double deg2rad(double d) { return d * kPi / 180.0; }
constexpr double rad2deg(double r) { return r * 180.0 / kPi; }

// Planar pose of the mobile base on the floor (world frame, z up).
struct Pose2 {
  double x = 0, y = 0, yaw = 0;
};

}  // namespace magpie
