#include "algo/model/par_file.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace magpie::model {

Result<std::vector<ViewPose>> read_par(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error::make(Err::not_found, "par file '%s' cannot be opened", path.c_str());
  std::string line;
  if (!std::getline(in, line)) return Error::make(Err::corrupt_data, "par file '%s' is empty", path.c_str());
  long n = 0;
  {
    std::istringstream head(line);
    if (!(head >> n) || n <= 0 || n > 100000)
      return Error::make(Err::corrupt_data, "par file '%s' line 1: bad view count", path.c_str());
  }
  std::vector<ViewPose> views;
  views.reserve(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) {
    if (!std::getline(in, line))
      return Error::make(Err::corrupt_data, "par file '%s': %ld views announced, %ld found", path.c_str(), n, i);
    std::istringstream s(line);
    ViewPose v;
    double k[9], r[9], t[3];
    s >> v.name;
    for (double& x : k) s >> x;
    for (double& x : r) s >> x;
    for (double& x : t) s >> x;
    if (!s) return Error::make(Err::corrupt_data, "par file '%s' line %ld: expected name + 21 numbers", path.c_str(), i + 2);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        v.K(a, b) = k[3 * a + b];
        v.R(a, b) = r[3 * a + b];
      }
    v.t = Vec3(t[0], t[1], t[2]);
    views.push_back(std::move(v));
  }
  return views;
}

Status write_par(const std::string& path, const std::vector<ViewPose>& views) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Error::make(Err::io, "cannot write '%s'", path.c_str());
  std::fprintf(f, "%zu\n", views.size());
  for (const ViewPose& v : views) {
    std::fprintf(f, "%s", v.name.c_str());
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) std::fprintf(f, " %.6f", v.K(a, b));
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) std::fprintf(f, " %.17g", v.R(a, b));
    for (int a = 0; a < 3; ++a) std::fprintf(f, " %.12g", v.t(a));
    std::fprintf(f, "\n");
  }
  if (std::fclose(f) != 0) return Error::make(Err::io, "write to '%s' failed", path.c_str());
  return ok_status();
}

}  // namespace magpie::model
