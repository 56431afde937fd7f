// `magpie render` against an independent projection: the rendered black-background silhouette
// must match the mesh's triangles projected with the written cameras_par.txt and the object
// pose in scene.json (OpenCV's polygon fill, not the renderer's rasterizer).
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "algo/mesh/builtin_objects.hpp"
#include "boards/emulator/render_cli.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {

struct ParCamera {
  std::string name;
  Eigen::Matrix3d K, R;
  Eigen::Vector3d t;
};

std::vector<ParCamera> read_par(const std::string& path) {
  std::ifstream f(path);
  std::size_t n = 0;
  f >> n;
  std::vector<ParCamera> cams(n);
  for (auto& c : cams) {
    f >> c.name;
    for (int i = 0; i < 9; ++i) f >> c.K(i / 3, i % 3);
    for (int i = 0; i < 9; ++i) f >> c.R(i / 3, i % 3);
    f >> c.t.x() >> c.t.y() >> c.t.z();
  }
  REQUIRE(f.good());
  return cams;
}

Eigen::Matrix4d read_pose(const std::string& scene_json) {
  std::ifstream f(scene_json);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  auto at = s.find("\"pose\"");
  REQUIRE(at != std::string::npos);
  const char* p = s.c_str() + s.find('[', at) + 1;
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i) {
    char* end = nullptr;
    T(i / 4, i % 4) = std::strtod(p, &end);
    REQUIRE(end != p);
    p = end + 1;  // skip the comma
  }
  return T;
}

double table_z(const std::string& scene_json) {
  std::ifstream f(scene_json);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  const auto at = s.find("\"table_z\":");
  REQUIRE(at != std::string::npos);
  return std::strtod(s.c_str() + at + 10, nullptr);
}

cv::Mat project_silhouette(const mesh::Mesh& m, const Eigen::Matrix4d& T, const ParCamera& c) {
  cv::Mat mask = cv::Mat::zeros(480, 640, CV_8U);
  constexpr int kShift = 8;  // sub-pixel vertex positions
  std::vector<cv::Point> pts(3);
  for (const auto& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector4d w = T * m.vertices[f[k]].cast<double>().homogeneous();
      const Eigen::Vector3d x = c.K * (c.R * w.head<3>() + c.t);
      // Pixel centres are at integer coordinates; fillConvexPoly fills centres inside.
      pts[k] = cv::Point(static_cast<int>(std::lround(x.x() / x.z() * (1 << kShift))),
                         static_cast<int>(std::lround(x.y() / x.z() * (1 << kShift))));
    }
    cv::fillConvexPoly(mask, pts, cv::Scalar(255), cv::LINE_8, kShift);
  }
  return mask;
}

double iou_of_view(const std::string& dir, const mesh::Mesh& m, const Eigen::Matrix4d& T, const ParCamera& c) {
  auto im = img::read_png(dir + "/" + c.name, 3);
  REQUIRE(im.ok());
  const cv::Mat truth = project_silhouette(m, T, c);
  long inter = 0, uni = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const std::uint8_t* p = im->row(y) + 3 * x;
      const bool rendered = (p[0] | p[1] | p[2]) != 0;
      const bool projected = truth.at<std::uint8_t>(y, x) != 0;
      inter += rendered && projected;
      uni += rendered || projected;
    }
  REQUIRE(uni > 1000);  // the object is in view
  return static_cast<double>(inter) / uni;
}

int run_render(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return emu::render_main(static_cast<int>(argv.size()), argv.data());
}

void check_dataset(const std::string& dir, const mesh::Mesh& m, int views) {
  const auto cams = read_par(dir + "/cameras_par.txt");
  REQUIRE(cams.size() == static_cast<std::size_t>(views));
  const Eigen::Matrix4d T = read_pose(dir + "/scene.json");
  CHECK(table_z(dir + "/scene.json") == Approx(0.72));
  // Standing on the desk by its lowest vertex.
  double lowest = 1e9;
  for (const auto& v : m.vertices) lowest = std::min(lowest, (T * v.cast<double>().homogeneous()).z());
  CHECK(lowest == Approx(0.72).margin(1e-6));
  for (const auto& c : cams) {
    INFO(c.name);
    CHECK((c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-9);
    const double iou = iou_of_view(dir, m, T, c);
    UNSCOPED_INFO("IoU " << iou);
    CHECK(iou >= 0.97);
  }
}

}  // namespace

TEST_CASE("render CLI: built-in bottle silhouettes match the independent projection", "[render][cli]") {
  const std::string dir = test::temp_dir("render_bottle");
  REQUIRE(run_render({"render", "--object", "builtin:bottle", "--views", "6", "--radius", "0.4", "--elevation", "25",
                      "--background", "black", "--seed", "3", "--out", dir}) == 0);
  auto m = mesh::make_builtin("bottle", 3);
  REQUIRE(m.ok());
  check_dataset(dir, *m, 6);
}

TEST_CASE("render CLI: YCB cracker box silhouettes match the independent projection", "[render][cli][data]") {
  MAGPIE_REQUIRE_DATA("ycb/003_cracker_box/textured.obj");
  const std::string obj = test::data_path("ycb/003_cracker_box/textured.obj");
  const std::string dir = test::temp_dir("render_cracker");
  REQUIRE(run_render({"render", "--object", obj, "--views", "4", "--radius", "0.5", "--elevation", "35", "--background",
                      "black", "--out", dir}) == 0);
  auto m = mesh::load_obj(obj);
  REQUIRE(m.ok());
  check_dataset(dir, *m, 4);
}

TEST_CASE("render CLI refuses bad arguments and missing meshes with an error code", "[render][cli]") {
  const std::string dir = test::temp_dir("render_bad");
  CHECK(run_render({"render", "--views", "3", "--out", dir}) == 2);
  CHECK(run_render({"render", "--object", "builtin:box", "--views", "0", "--out", dir}) == 2);
  CHECK(run_render({"render", "--object", "builtin:box", "--views", "2", "--background", "grey", "--out", dir}) == 2);
  CHECK(run_render({"render", "--object", dir + "/missing.obj", "--views", "2", "--out", dir}) == 1);
  CHECK(run_render({"render", "--object", "builtin:teapot", "--views", "2", "--out", dir}) == 1);
}
