#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "algo/pointcloud/ply_io.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {

std::vector<pc::OrientedPoint> sample_points() {
  std::vector<pc::OrientedPoint> pts;
  for (int i = 0; i < 50; ++i) {
    pc::OrientedPoint p;
    p.x = 0.001f * i;
    p.y = -0.5f + 0.01f * i;
    p.z = 0.25f;
    const float a = 0.1f * i;
    p.nx = std::cos(a);
    p.ny = std::sin(a);
    p.nz = 0;
    p.r = static_cast<std::uint8_t>(i);
    p.g = static_cast<std::uint8_t>(2 * i);
    p.b = 200;
    p.has_color = true;
    pts.push_back(p);
  }
  return pts;
}

void write_text(const std::string& path, const std::string& s) {
  std::ofstream(path, std::ios::binary) << s;
}

}  // namespace

TEST_CASE("ply round trip keeps points, normals and colours in ASCII and binary", "[ply]") {
  const auto pts = sample_points();
  const std::string dir = test::temp_dir("ply_roundtrip");
  for (auto fmt : {pc::PlyFormat::ascii, pc::PlyFormat::binary_little_endian}) {
    const std::string path = dir + (fmt == pc::PlyFormat::ascii ? "/a.ply" : "/b.ply");
    REQUIRE(pc::write_ply(path, pts, fmt, true).ok());
    auto r = pc::read_ply(path);
    REQUIRE(r.ok());
    REQUIRE(r->has_normals);
    REQUIRE(r->has_color);
    REQUIRE(r->points.size() == pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      CHECK(r->points[i].x == Approx(pts[i].x).margin(1e-7));
      CHECK(r->points[i].y == Approx(pts[i].y).margin(1e-7));
      CHECK(r->points[i].nx == Approx(pts[i].nx).margin(1e-5));
      CHECK(r->points[i].ny == Approx(pts[i].ny).margin(1e-5));
      CHECK(r->points[i].g == pts[i].g);
      CHECK(r->points[i].has_color);
    }
  }
}

TEST_CASE("ply reader accepts Open3D-style double coordinates, extra properties and faces", "[ply]") {
  // Open3D writes double x/y/z and MeshLab adds faces and alpha; both must be read.
  const std::string dir = test::temp_dir("ply_open3d");
  const std::string path = dir + "/o3d.ply";
  std::string s =
      "ply\nformat binary_little_endian 1.0\ncomment Created by Open3D\nelement vertex 2\n"
      "property double x\nproperty double y\nproperty double z\n"
      "property double nx\nproperty double ny\nproperty double nz\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 2; ++i) {
    double v[6] = {1.0 + i, 2.0, 3.0, 0.0, 0.0, 1.0};
    s.append(reinterpret_cast<const char*>(v), sizeof v);
    const unsigned char c[4] = {10, 20, 30, 255};
    s.append(reinterpret_cast<const char*>(c), 4);
  }
  const unsigned char n = 3;
  s.append(reinterpret_cast<const char*>(&n), 1);
  const int idx[3] = {0, 1, 0};
  s.append(reinterpret_cast<const char*>(idx), sizeof idx);
  write_text(path, s);
  auto r = pc::read_ply(path);
  REQUIRE(r.ok());
  REQUIRE(r->points.size() == 2);
  CHECK(r->points[1].x == 2.0f);
  CHECK(r->points[1].nz == 1.0f);
  CHECK(r->points[0].b == 30);
}

TEST_CASE("ply reader reads ASCII without colours and says normals are missing", "[ply]") {
  const std::string dir = test::temp_dir("ply_ascii");
  write_text(dir + "/n.ply",
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
             "property float nx\nproperty float ny\nproperty float nz\nend_header\n"
             "0 0 0 0 0 1\n1e-3 2 3 1 0 0\n");
  auto r = pc::read_ply(dir + "/n.ply");
  REQUIRE(r.ok());
  CHECK(r->has_normals);
  CHECK_FALSE(r->has_color);
  CHECK(r->points[1].x == Approx(0.001f));

  write_text(dir + "/p.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
             "end_header\n0 0 0\n");
  auto p = pc::read_ply(dir + "/p.ply");
  REQUIRE(p.ok());
  CHECK_FALSE(p->has_normals);
}

TEST_CASE("ply reader rejects corrupt files with an error value", "[ply]") {
  const std::string dir = test::temp_dir("ply_bad");
  CHECK(pc::read_ply(dir + "/missing.ply").error().code == Err::not_found);

  write_text(dir + "/notply.ply", "hello\n");
  CHECK(pc::read_ply(dir + "/notply.ply").error().code == Err::corrupt_data);

  // Binary claiming a million vertices with 24 bytes of data: corrupt, not a huge allocation.
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n";
  s.append(24, '\0');
  write_text(dir + "/short.ply", s);
  CHECK(pc::read_ply(dir + "/short.ply").error().code == Err::corrupt_data);

  write_text(dir + "/trunc.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
             "end_header\n0 0 0\n1 1\n");
  CHECK(pc::read_ply(dir + "/trunc.ply").error().code == Err::corrupt_data);

  write_text(dir + "/word.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
             "end_header\n0 zero 0\n");
  CHECK(pc::read_ply(dir + "/word.ply").error().code == Err::corrupt_data);

  write_text(dir + "/nohdr.ply", "ply\nformat ascii 1.0\nelement vertex 1\n");
  CHECK(pc::read_ply(dir + "/nohdr.ply").error().code == Err::corrupt_data);
}
