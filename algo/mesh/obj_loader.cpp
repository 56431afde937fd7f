// Wavefront OBJ + MTL reader. Reads the whole file once and parses it in place with
// std::from_chars (locale-free, no exceptions); a 16k-face YCB scan loads in milliseconds,
// the 4096x4096 PNG texture dominates.
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string_view>

#include "algo/mesh/mesh.hpp"

namespace magpie::mesh {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};

Result<std::string> read_text_file(const std::string& path, const char* what) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) return Error::make(Err::not_found, "cannot open %s '%s'", what, path.c_str());
  std::string text;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f.get())) > 0) text.append(buf, n);
  if (std::ferror(f.get())) return Error::make(Err::io, "read error on %s '%s'", what, path.c_str());
  return text;
}

// A cursor over one line.
struct LineScanner {
  const char* p;
  const char* end;
  void skip_space() {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  }
  bool at_end() {
    skip_space();
    return p >= end;
  }
  std::string_view word() {
    skip_space();
    const char* b = p;
    while (p < end && *p != ' ' && *p != '\t' && *p != '\r') ++p;
    return {b, static_cast<std::size_t>(p - b)};
  }
  bool number(float& out) {
    skip_space();
    if (p < end && *p == '+') ++p;  // from_chars rejects a leading '+'
    auto r = std::from_chars(p, end, out);
    if (r.ec != std::errc()) return false;
    p = r.ptr;
    return true;
  }
  std::string_view rest() {
    skip_space();
    const char* e = end;
    while (e > p && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) --e;
    return {p, static_cast<std::size_t>(e - p)};
  }
};

// OBJ indices are 1-based; negative ones count back from the latest element.
bool resolve_index(std::string_view tok, std::size_t count, std::int32_t& out) {
  long v = 0;
  auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || v == 0) return false;
  const long idx = v > 0 ? v - 1 : static_cast<long>(count) + v;
  if (idx < 0 || idx >= static_cast<long>(count)) return false;
  out = static_cast<std::int32_t>(idx);
  return true;
}

// One face corner "v", "v/vt", "v//vn" or "v/vt/vn".
struct Corner {
  std::int32_t v = -1, vt = -1, vn = -1;
};

bool parse_corner(std::string_view tok, const Mesh& m, Corner& c) {
  std::string_view parts[3];
  int n = 0;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= tok.size(); ++i) {
    if (i == tok.size() || tok[i] == '/') {
      if (n == 3) return false;
      parts[n++] = tok.substr(start, i - start);
      start = i + 1;
    }
  }
  if (!resolve_index(parts[0], m.vertices.size(), c.v)) return false;
  if (n > 1 && !parts[1].empty() && !resolve_index(parts[1], m.uvs.size(), c.vt)) return false;
  if (n > 2 && !parts[2].empty() && !resolve_index(parts[2], m.normals.size(), c.vn)) return false;
  return true;
}

// Reads the MTL and returns the path of the first map_Kd (empty when none).
Result<std::string> find_diffuse_map(const std::filesystem::path& mtl_path) {
  auto text = read_text_file(mtl_path.string(), "material file");
  if (!text) return text.error();
  const char* p = text->data();
  const char* end = p + text->size();
  while (p < end) {
    const char* eol = p;
    while (eol < end && *eol != '\n') ++eol;
    LineScanner ls{p, eol};
    if (ls.word() == "map_Kd") {
      // Options (-s 1 1 1, -clamp on, ...) come before the file name: the name is the last token.
      std::string_view rest = ls.rest();
      const auto sp = rest.find_last_of(" \t");
      std::string_view name = sp == std::string_view::npos ? rest : rest.substr(sp + 1);
      if (name.empty()) return Error::make(Err::corrupt_data, "'%s': map_Kd without a file name", mtl_path.c_str());
      return (mtl_path.parent_path() / std::string(name)).string();
    }
    p = eol + 1;
  }
  return std::string();
}

// Faces without uvs (or normals) in a mesh whose other faces have them point at one extra
// default entry, so face_uvs stays parallel to faces.
void pad_missing(std::vector<std::array<std::int32_t, 3>>& per_face, std::size_t n_faces,
                 std::int32_t default_index) {
  for (std::size_t i = per_face.size(); i < n_faces; ++i) per_face.push_back({default_index, default_index, default_index});
}

}  // namespace

Result<Mesh> load_obj(const std::string& path) {
  auto text = read_text_file(path, "mesh");
  if (!text) return text.error();
  namespace fs = std::filesystem;
  const fs::path obj_path(path);

  Mesh m;
  m.name = obj_path.parent_path().filename().string();
  if (m.name.empty()) m.name = obj_path.stem().string();
  std::string mtllib;
  std::vector<Corner> poly;
  poly.reserve(16);

  const char* p = text->data();
  const char* end = p + text->size();
  int line_no = 0;
  while (p < end) {
    ++line_no;
    const char* eol = p;
    while (eol < end && *eol != '\n') ++eol;
    LineScanner ls{p, eol};
    const std::string_view key = ls.word();
    auto bad = [&](const char* what) {
      return Error::make(Err::corrupt_data, "'%s' line %d: %s", path.c_str(), line_no, what);
    };
    if (key == "v") {
      Eigen::Vector3f v;
      if (!ls.number(v.x()) || !ls.number(v.y()) || !ls.number(v.z())) return bad("bad vertex");
      m.vertices.push_back(v);
    } else if (key == "vt") {
      Eigen::Vector2f t(0, 0);
      if (!ls.number(t.x())) return bad("bad texture coordinate");
      if (!ls.at_end() && !ls.number(t.y())) return bad("bad texture coordinate");
      m.uvs.push_back(t);
    } else if (key == "vn") {
      Eigen::Vector3f n;
      if (!ls.number(n.x()) || !ls.number(n.y()) || !ls.number(n.z())) return bad("bad normal");
      m.normals.push_back(n);
    } else if (key == "f") {
      poly.clear();
      while (!ls.at_end()) {
        Corner c;
        if (!parse_corner(ls.word(), m, c)) return bad("bad or out-of-range face index");
        poly.push_back(c);
      }
      if (poly.size() < 3) return bad("face with fewer than 3 corners");
      // Fan the polygon around its first corner (OBJ polygons are convex and planar).
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
        const Corner& a = poly[0];
        const Corner& b = poly[i];
        const Corner& c = poly[i + 1];
        m.faces.push_back({a.v, b.v, c.v});
        if (a.vt >= 0 && b.vt >= 0 && c.vt >= 0) {
          if (m.face_uvs.size() + 1 < m.faces.size()) pad_missing(m.face_uvs, m.faces.size() - 1, -1);
          m.face_uvs.push_back({a.vt, b.vt, c.vt});
        }
        if (a.vn >= 0 && b.vn >= 0 && c.vn >= 0) {
          if (m.face_normals.size() + 1 < m.faces.size()) pad_missing(m.face_normals, m.faces.size() - 1, -1);
          m.face_normals.push_back({a.vn, b.vn, c.vn});
        }
      }
    } else if (key == "mtllib") {
      if (mtllib.empty()) mtllib = std::string(ls.rest());
    }
    // o, g, s, usemtl, l, p, comments: not needed for one textured object.
    p = eol + 1;
  }
  if (m.vertices.empty()) return Error::make(Err::corrupt_data, "'%s': no vertices", path.c_str());
  if (m.faces.empty()) return Error::make(Err::corrupt_data, "'%s': no faces", path.c_str());

  // Mixed faces: give the ones without uvs / normals a default entry.
  auto finish = [&](std::vector<std::array<std::int32_t, 3>>& per_face, auto& pool, auto dflt) {
    if (per_face.empty()) return;
    bool missing = per_face.size() < m.faces.size();
    for (const auto& f : per_face) missing = missing || f[0] < 0;
    if (missing) {
      const auto d = static_cast<std::int32_t>(pool.size());
      pool.push_back(dflt);
      for (auto& f : per_face)
        for (auto& i : f)
          if (i < 0) i = d;
      pad_missing(per_face, m.faces.size(), d);
    }
  };
  finish(m.face_uvs, m.uvs, Eigen::Vector2f(0, 0));
  finish(m.face_normals, m.normals, Eigen::Vector3f(0, 0, 1));

  if (!mtllib.empty() && !m.face_uvs.empty()) {
    const fs::path mtl_path = obj_path.parent_path() / mtllib;
    auto map = find_diffuse_map(mtl_path);
    if (!map) return map.error();
    if (!map->empty()) {
      auto tex = img::read_png(*map, 3);
      if (!tex) return tex.error();
      if (tex->width <= 0 || tex->height <= 0)
        return Error::make(Err::corrupt_data, "texture '%s' is empty", map->c_str());
      m.texture = std::move(*tex);
    }
  }
  MAGPIE_TRY(validate(m));
  return m;
}

}  // namespace magpie::mesh
