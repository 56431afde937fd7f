// PLY point clouds as Open3D and MeshLab write them: ASCII, binary_little_endian (and
// binary_big_endian); vertex properties x y z, nx ny nz (or normal_x ..), red green blue
// (uchar, or float in [0,1]); other properties and elements (faces, lists) are skipped.
// Bad files give Err::not_found / io / corrupt_data with the path and what was wrong.
#pragma once
#include <span>
#include <string>

#include "algo/core/result.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::pc {

enum class PlyFormat { ascii, binary_little_endian };

Result<PointCloud> read_ply(const std::string& path);
// Parses a whole PLY file already in memory (`what` names it in error messages).
Result<PointCloud> parse_ply(std::span<const char> bytes, const char* what);

// The PLY file's bytes: x y z nx ny nz (float), plus red green blue (uchar) when with_color
// (points without colour get grey); binary is little-endian whatever the host.
std::string encode_ply(std::span<const OrientedPoint> points, PlyFormat format, bool with_color);
// Writes encode_ply's bytes to `path`.
Status write_ply(const std::string& path, std::span<const OrientedPoint> points, PlyFormat format,
                 bool with_color);

}  // namespace magpie::pc
