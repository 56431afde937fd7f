// Built-in objects that need no external data: a printed box, a can, a bottle (a lathe
// profile), each with its own non-repeating label texture from a seed, and a plain untextured
// box for negative tests (feature tracking must fail honestly on it).
// Frame: origin at the centre of the base, Z up, metres; every one fits an 85 mm gripper
// across at least one side (box 60 mm, can 66 mm, bottle 70 mm).
#pragma once
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "algo/mesh/mesh.hpp"

namespace magpie::mesh {

// Names accepted by make_builtin: "box", "can", "bottle", "plain".
std::span<const std::string_view> builtin_names();

// Unknown name -> Err::not_found listing the names.
Result<Mesh> make_builtin(std::string_view name, std::uint64_t seed = 1);

Mesh make_box(const Eigen::Vector3f& size, std::uint64_t seed, bool textured = true);
Mesh make_can(float radius, float height, std::uint64_t seed, int segments = 64);
Mesh make_bottle(std::uint64_t seed, int segments = 64);

// A solid of revolution about Z through the profile points (r, z), walked from the bottom
// centre outwards and up to the top centre; the label texture wraps once around.
Mesh make_lathe(std::span<const Eigen::Vector2f> profile, int segments, img::Image8 texture, std::string name);

}  // namespace magpie::mesh
