// load_obj: the OBJ subset YCB and exporters write, and clear errors for bad files.
#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "algo/mesh/mesh.hpp"
#include "tests/emulator/mesh_test_shapes.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {

void write_png_2x2(const std::string& path) {
  const std::uint8_t px[12] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  REQUIRE(img::write_png(path, px, 2, 2, 3).ok());
}

const char* kQuadObj =
    "# a unit square as one polygon, then a triangle with negative indices\n"
    "mtllib quad.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "vn 0 0 1\n"
    "usemtl m\n"
    "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
    "v 0 0 1\n"
    "f -5/-4 -4/-3 -1/-1\n";

}  // namespace

TEST_CASE("load_obj fans polygons, resolves negative indices and reads the MTL texture", "[mesh]") {
  const std::string dir = test::temp_dir("mesh_obj_quad");
  test::write_text(dir + "/quad.obj", kQuadObj);
  test::write_text(dir + "/quad.mtl", "newmtl m\nKd 1 1 1\nmap_Kd -s 1 1 1 tex.png\n");
  write_png_2x2(dir + "/tex.png");
  auto m = mesh::load_obj(dir + "/quad.obj");
  REQUIRE(m.ok());
  CHECK(m->vertices.size() == 5);
  REQUIRE(m->faces.size() == 3);
  CHECK(m->faces[0] == std::array<std::int32_t, 3>{0, 1, 2});
  CHECK(m->faces[1] == std::array<std::int32_t, 3>{0, 2, 3});
  CHECK(m->faces[2] == std::array<std::int32_t, 3>{0, 1, 4});  // -5 of 5 vertices = first
  REQUIRE(m->face_uvs.size() == 3);
  CHECK(m->face_uvs[2] == std::array<std::int32_t, 3>{0, 1, 3});
  CHECK(m->textured());
  CHECK(m->texture.width == 2);
  CHECK(m->texture.row(0)[0] == 255);
  // The last face has no normal: it points at one added default normal.
  REQUIRE(m->face_normals.size() == 3);
  CHECK(m->face_normals[0][0] == 0);
  CHECK(m->face_normals[2][0] == static_cast<int>(m->normals.size()) - 1);
  const auto b = mesh::bounds(*m);
  CHECK(b.lo.isApprox(Eigen::Vector3f(0, 0, 0)));
  CHECK(b.hi.isApprox(Eigen::Vector3f(1, 1, 1)));
  CHECK(mesh::face_normal(*m, 0).isApprox(Eigen::Vector3f(0, 0, 1)));
}

TEST_CASE("load_obj reports missing and corrupt files with their path", "[mesh]") {
  const std::string dir = test::temp_dir("mesh_obj_errors");
  auto has_path = [](const Error& e, const std::string& p) { return std::strstr(e.text, p.c_str()) != nullptr; };

  SECTION("missing OBJ") {
    auto m = mesh::load_obj(dir + "/nope.obj");
    REQUIRE_FALSE(m.ok());
    CHECK(m.error().code == Err::not_found);
    CHECK(has_path(m.error(), "nope.obj"));
  }
  SECTION("missing MTL") {
    test::write_text(dir + "/a.obj", kQuadObj);
    auto m = mesh::load_obj(dir + "/a.obj");
    REQUIRE_FALSE(m.ok());
    CHECK(m.error().code == Err::not_found);
    CHECK(has_path(m.error(), "quad.mtl"));
  }
  SECTION("missing texture") {
    test::write_text(dir + "/a.obj", kQuadObj);
    test::write_text(dir + "/quad.mtl", "newmtl m\nmap_Kd gone.png\n");
    auto m = mesh::load_obj(dir + "/a.obj");
    REQUIRE_FALSE(m.ok());
    CHECK(m.error().code == Err::not_found);
    CHECK(has_path(m.error(), "gone.png"));
  }
  SECTION("truncated texture") {
    test::write_text(dir + "/a.obj", kQuadObj);
    test::write_text(dir + "/quad.mtl", "newmtl m\nmap_Kd tex.png\n");
    write_png_2x2(dir + "/full.png");
    const auto size = std::filesystem::file_size(dir + "/full.png");
    std::filesystem::copy_file(dir + "/full.png", dir + "/tex.png");
    std::filesystem::resize_file(dir + "/tex.png", size / 2);
    auto m = mesh::load_obj(dir + "/a.obj");
    REQUIRE_FALSE(m.ok());
    CHECK(m.error().code == Err::corrupt_data);
    CHECK(has_path(m.error(), "tex.png"));
  }
  SECTION("not a PNG") {
    test::write_text(dir + "/a.obj", kQuadObj);
    test::write_text(dir + "/quad.mtl", "newmtl m\nmap_Kd tex.png\n");
    test::write_text(dir + "/tex.png", "this is not an image");
    auto m = mesh::load_obj(dir + "/a.obj");
    REQUIRE_FALSE(m.ok());
    CHECK(m.error().code == Err::corrupt_data);
  }
  SECTION("face index out of range") {
    test::write_text(dir + "/a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    auto m = mesh::load_obj(dir + "/a.obj");
    REQUIRE_FALSE(m.ok());
    CHECK(m.error().code == Err::corrupt_data);
    CHECK(has_path(m.error(), "a.obj"));
    CHECK(std::strstr(m.error().text, "line 4") != nullptr);
  }
  SECTION("zero index and garbage numbers") {
    test::write_text(dir + "/a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    CHECK(mesh::load_obj(dir + "/a.obj").error().code == Err::corrupt_data);
    test::write_text(dir + "/b.obj", "v 0 zero 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    CHECK(mesh::load_obj(dir + "/b.obj").error().code == Err::corrupt_data);
  }
  SECTION("file cut off mid-line and before the faces") {
    test::write_text(dir + "/a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/");
    CHECK(mesh::load_obj(dir + "/a.obj").error().code == Err::corrupt_data);
    test::write_text(dir + "/b.obj", "v 0 0 0\nv 1 0 0\nv 0 1");
    CHECK(mesh::load_obj(dir + "/b.obj").error().code == Err::corrupt_data);
    test::write_text(dir + "/c.obj", "");
    CHECK(mesh::load_obj(dir + "/c.obj").error().code == Err::corrupt_data);
  }
}

TEST_CASE("load_obj reads a real YCB scan with its 4096x4096 texture", "[mesh][data]") {
  MAGPIE_REQUIRE_DATA("ycb/003_cracker_box/textured.obj");
  auto m = mesh::load_obj(test::data_path("ycb/003_cracker_box/textured.obj"));
  REQUIRE(m.ok());
  CHECK(m->faces.size() == 16384);
  CHECK(m->textured());
  CHECK(m->texture.width == 4096);
  CHECK(m->texture.height == 4096);
  CHECK(m->name == "003_cracker_box");
  // README: 0.072 x 0.164 x 0.213 m.
  const Eigen::Vector3f size = mesh::bounds(*m).size();
  CHECK(size.x() == Approx(0.072).margin(0.006));
  CHECK(size.y() == Approx(0.164).margin(0.006));
  CHECK(size.z() == Approx(0.213).margin(0.006));
}
