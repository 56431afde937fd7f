#include "algo/pointcloud/ply_io.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string_view>
#include <vector>

namespace magpie::pc {
namespace {

enum class Scalar { none, i8, u8, i16, u16, i32, u32, f32, f64 };

Scalar scalar_from_name(std::string_view s) {
  if (s == "char" || s == "int8") return Scalar::i8;
  if (s == "uchar" || s == "uint8") return Scalar::u8;
  if (s == "short" || s == "int16") return Scalar::i16;
  if (s == "ushort" || s == "uint16") return Scalar::u16;
  if (s == "int" || s == "int32") return Scalar::i32;
  if (s == "uint" || s == "uint32") return Scalar::u32;
  if (s == "float" || s == "float32") return Scalar::f32;
  if (s == "double" || s == "float64") return Scalar::f64;
  return Scalar::none;
}

std::size_t scalar_size(Scalar s) {
  switch (s) {
    case Scalar::i8: case Scalar::u8: return 1;
    case Scalar::i16: case Scalar::u16: return 2;
    case Scalar::i32: case Scalar::u32: case Scalar::f32: return 4;
    case Scalar::f64: return 8;
    case Scalar::none: break;
  }
  return 0;
}

// Which field of an OrientedPoint a vertex property feeds.
enum class Field { skip, x, y, z, nx, ny, nz, r, g, b };

Field field_from_name(std::string_view s) {
  if (s == "x") return Field::x;
  if (s == "y") return Field::y;
  if (s == "z") return Field::z;
  if (s == "nx" || s == "normal_x") return Field::nx;
  if (s == "ny" || s == "normal_y") return Field::ny;
  if (s == "nz" || s == "normal_z") return Field::nz;
  if (s == "red" || s == "diffuse_red") return Field::r;
  if (s == "green" || s == "diffuse_green") return Field::g;
  if (s == "blue" || s == "diffuse_blue") return Field::b;
  return Field::skip;
}

struct Property {
  Scalar type = Scalar::none;       // value type (list items for a list)
  Scalar count_type = Scalar::none; // != none: a list with this count type
  Field field = Field::skip;
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> props;
};

enum class Encoding { ascii, le, be };

// Splits off the next whitespace-separated token of `s`.
std::string_view next_token(std::string_view& s) {
  std::size_t i = 0;
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r' || s[i] == '\n')) ++i;
  std::size_t j = i;
  while (j < s.size() && !(s[j] == ' ' || s[j] == '\t' || s[j] == '\r' || s[j] == '\n')) ++j;
  std::string_view t = s.substr(i, j - i);
  s.remove_prefix(j);
  return t;
}

double read_binary(const char* p, Scalar t, bool swap) {
  unsigned char b[8];
  const std::size_t n = scalar_size(t);
  std::memcpy(b, p, n);
  if (swap)
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  switch (t) {
    case Scalar::i8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
    case Scalar::u8: return b[0];
    case Scalar::i16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
    case Scalar::u16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
    case Scalar::i32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    case Scalar::u32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case Scalar::f32: { float v; std::memcpy(&v, b, 4); return v; }
    case Scalar::f64: { double v; std::memcpy(&v, b, 8); return v; }
    case Scalar::none: break;
  }
  return 0;
}

// Stores one property value; colours given as floats are taken to be in [0,1].
void store(OrientedPoint& p, Field f, Scalar t, double v) {
  auto colour = [&](double c) -> std::uint8_t {
    if (t == Scalar::f32 || t == Scalar::f64) c *= 255.0;
    if (!(c >= 0)) c = 0;
    if (c > 255) c = 255;
    return static_cast<std::uint8_t>(std::lround(c));
  };
  switch (f) {
    case Field::x: p.x = static_cast<float>(v); break;
    case Field::y: p.y = static_cast<float>(v); break;
    case Field::z: p.z = static_cast<float>(v); break;
    case Field::nx: p.nx = static_cast<float>(v); break;
    case Field::ny: p.ny = static_cast<float>(v); break;
    case Field::nz: p.nz = static_cast<float>(v); break;
    case Field::r: p.r = colour(v); break;
    case Field::g: p.g = colour(v); break;
    case Field::b: p.b = colour(v); break;
    case Field::skip: break;
  }
}

struct Header {
  Encoding enc = Encoding::ascii;
  std::vector<Element> elements;
  std::size_t body = 0;  // offset of the first byte after end_header's newline
};

Result<Header> parse_header(std::string_view all, const char* what) {
  Header h;
  if (all.substr(0, 3) != "ply")
    return Error::make(Err::corrupt_data, "%s: not a PLY file (no 'ply' magic)", what);
  std::size_t pos = 0;
  bool have_format = false;
  for (int line_no = 1;; ++line_no) {
    const std::size_t nl = all.find('\n', pos);
    if (nl == std::string_view::npos)
      return Error::make(Err::corrupt_data, "%s: PLY header has no end_header", what);
    std::string_view line = all.substr(pos, nl - pos);
    pos = nl + 1;
    std::string_view rest = line;
    const std::string_view kw = next_token(rest);
    if (kw == "ply" || kw == "comment" || kw == "obj_info" || kw.empty()) continue;
    if (kw == "end_header") break;
    if (kw == "format") {
      const std::string_view f = next_token(rest);
      if (f == "ascii") h.enc = Encoding::ascii;
      else if (f == "binary_little_endian") h.enc = Encoding::le;
      else if (f == "binary_big_endian") h.enc = Encoding::be;
      else return Error::make(Err::corrupt_data, "%s: unknown PLY format '%.*s'", what, int(f.size()), f.data());
      have_format = true;
    } else if (kw == "element") {
      Element e;
      e.name = std::string(next_token(rest));
      const std::string_view n = next_token(rest);
      unsigned long long c = 0;
      auto r = std::from_chars(n.data(), n.data() + n.size(), c);
      if (r.ec != std::errc() || e.name.empty())
        return Error::make(Err::corrupt_data, "%s: header line %d: bad element line", what, line_no);
      e.count = static_cast<std::size_t>(c);
      h.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (h.elements.empty())
        return Error::make(Err::corrupt_data, "%s: header line %d: property before element", what, line_no);
      Property p;
      std::string_view t = next_token(rest);
      if (t == "list") {
        p.count_type = scalar_from_name(next_token(rest));
        t = next_token(rest);
        if (p.count_type == Scalar::none || p.count_type == Scalar::f32 || p.count_type == Scalar::f64)
          return Error::make(Err::corrupt_data, "%s: header line %d: bad list count type", what, line_no);
      }
      p.type = scalar_from_name(t);
      if (p.type == Scalar::none)
        return Error::make(Err::corrupt_data, "%s: header line %d: unknown type '%.*s'", what, line_no,
                           int(t.size()), t.data());
      const std::string_view name = next_token(rest);
      if (h.elements.back().name == "vertex" && p.count_type == Scalar::none) p.field = field_from_name(name);
      h.elements.back().props.push_back(p);
    } else {
      return Error::make(Err::corrupt_data, "%s: header line %d: unknown keyword '%.*s'", what, line_no,
                         int(kw.size()), kw.data());
    }
  }
  if (!have_format) return Error::make(Err::corrupt_data, "%s: PLY header has no format line", what);
  h.body = pos;
  return h;
}

// Which fields the vertex element carries.
struct Fields {
  bool xyz = false, normals = false, color = false;
};

Fields vertex_fields(const Element& e) {
  bool seen[10] = {};
  for (const Property& p : e.props) seen[static_cast<int>(p.field)] = true;
  auto has = [&](Field f) { return seen[static_cast<int>(f)]; };
  return {has(Field::x) && has(Field::y) && has(Field::z), has(Field::nx) && has(Field::ny) && has(Field::nz),
          has(Field::r) && has(Field::g) && has(Field::b)};
}

Status parse_ascii_body(std::string_view body, const Header& h, PointCloud& out, const char* what) {
  std::size_t line_no = 0;
  for (const Element& e : h.elements) {
    const bool is_vertex = e.name == "vertex";
    for (std::size_t i = 0; i < e.count; ++i) {
      ++line_no;
      OrientedPoint pt;
      for (const Property& p : e.props) {
        std::size_t items = 1;
        if (p.count_type != Scalar::none) {
          const std::string_view t = next_token(body);
          unsigned long long n = 0;
          if (std::from_chars(t.data(), t.data() + t.size(), n).ec != std::errc())
            return Error::make(Err::corrupt_data, "%s: element '%s' #%zu: bad list count", what, e.name.c_str(), i);
          items = static_cast<std::size_t>(n);
        }
        for (std::size_t k = 0; k < items; ++k) {
          const std::string_view t = next_token(body);
          if (t.empty())
            return Error::make(Err::corrupt_data, "%s: truncated at element '%s' #%zu of %zu", what,
                               e.name.c_str(), i, e.count);
          if (p.field == Field::skip) continue;
          double v = 0;
          auto r = std::from_chars(t.data(), t.data() + t.size(), v);
          if (r.ec != std::errc() && !(t == "nan" || t == "-nan"))
            return Error::make(Err::corrupt_data, "%s: vertex %zu: '%.*s' is not a number", what, i,
                               int(std::min<std::size_t>(t.size(), 20)), t.data());
          if (r.ec != std::errc()) v = std::nan("");
          store(pt, p.field, p.type, v);
        }
      }
      if (is_vertex) out.points.push_back(pt);
    }
  }
  return ok_status();
}

Status parse_binary_body(std::span<const char> body, const Header& h, PointCloud& out, const char* what) {
  const bool swap = (h.enc == Encoding::le) != (std::endian::native == std::endian::little);
  std::size_t at = 0;
  for (const Element& e : h.elements) {
    const bool is_vertex = e.name == "vertex";
    bool fixed = true;
    std::size_t stride = 0;
    for (const Property& p : e.props) {
      fixed = fixed && p.count_type == Scalar::none;
      stride += scalar_size(p.type);
    }
    // A count larger than the file could hold is corrupt, not a reason to reserve gigabytes.
    if (fixed && stride > 0 && e.count > (body.size() - at) / stride)
      return Error::make(Err::corrupt_data, "%s: element '%s' claims %zu items but the file is too short", what,
                         e.name.c_str(), e.count);
    if (is_vertex) out.points.reserve(e.count);
    for (std::size_t i = 0; i < e.count; ++i) {
      OrientedPoint pt;
      for (const Property& p : e.props) {
        std::size_t items = 1;
        if (p.count_type != Scalar::none) {
          const std::size_t cs = scalar_size(p.count_type);
          if (at + cs > body.size())
            return Error::make(Err::corrupt_data, "%s: truncated in element '%s'", what, e.name.c_str());
          const double n = read_binary(body.data() + at, p.count_type, swap);
          at += cs;
          if (n < 0) return Error::make(Err::corrupt_data, "%s: negative list count", what);
          items = static_cast<std::size_t>(n);
        }
        const std::size_t sz = scalar_size(p.type);
        if (items > (body.size() - at) / sz)
          return Error::make(Err::corrupt_data, "%s: truncated at element '%s' #%zu of %zu", what,
                             e.name.c_str(), i, e.count);
        if (p.field != Field::skip) store(pt, p.field, p.type, read_binary(body.data() + at, p.type, swap));
        at += items * sz;
      }
      if (is_vertex) out.points.push_back(pt);
    }
  }
  return ok_status();
}

}  // namespace

Result<PointCloud> parse_ply(std::span<const char> bytes, const char* what) {
  const std::string_view all(bytes.data(), bytes.size());
  auto h = parse_header(all, what);
  if (!h) return h.error();
  const Element* vertex = nullptr;
  for (const Element& e : h->elements)
    if (e.name == "vertex") vertex = &e;
  if (vertex == nullptr) return Error::make(Err::corrupt_data, "%s: PLY has no vertex element", what);
  const Fields f = vertex_fields(*vertex);
  if (!f.xyz) return Error::make(Err::corrupt_data, "%s: PLY vertices lack x y z", what);

  PointCloud out;
  out.has_normals = f.normals;
  out.has_color = f.color;
  Status s = h->enc == Encoding::ascii ? parse_ascii_body(all.substr(h->body), *h, out, what)
                                       : parse_binary_body(bytes.subspan(h->body), *h, out, what);
  if (!s) return s.error();
  if (f.color)
    for (auto& p : out.points) p.has_color = true;
  return out;
}

Result<PointCloud> read_ply(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error::make(Err::not_found, "cannot open '%s'", path.c_str());
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error::make(Err::io, "read error on '%s'", path.c_str());
  return parse_ply(bytes, path.c_str());
}

std::string encode_ply(std::span<const OrientedPoint> points, PlyFormat format, bool with_color) {
  const bool ascii = format == PlyFormat::ascii;
  char head[400];
  std::snprintf(head, sizeof head,
                "ply\nformat %s 1.0\ncomment magpie oriented points\nelement vertex %zu\n"
                "property float x\nproperty float y\nproperty float z\n"
                "property float nx\nproperty float ny\nproperty float nz\n%s"
                "end_header\n",
                ascii ? "ascii" : "binary_little_endian", points.size(),
                with_color ? "property uchar red\nproperty uchar green\nproperty uchar blue\n" : "");
  std::string out(head);
  out.reserve(out.size() + points.size() * (ascii ? 80 : 27));
  char buf[160];
  for (const OrientedPoint& p : points) {
    const std::uint8_t rgb[3] = {p.has_color ? p.r : std::uint8_t(128), p.has_color ? p.g : std::uint8_t(128),
                                 p.has_color ? p.b : std::uint8_t(128)};
    if (ascii) {
      int n = std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.6g %.6g %.6g", p.x, p.y, p.z, p.nx, p.ny, p.nz);
      if (with_color) n += std::snprintf(buf + n, sizeof buf - n, " %u %u %u", rgb[0], rgb[1], rgb[2]);
      buf[n++] = '\n';
      out.append(buf, static_cast<std::size_t>(n));
    } else {
      float v[6] = {p.x, p.y, p.z, p.nx, p.ny, p.nz};
      if constexpr (std::endian::native != std::endian::little) {
        for (float& f : v) f = std::bit_cast<float>(__builtin_bswap32(std::bit_cast<std::uint32_t>(f)));
      }
      out.append(reinterpret_cast<const char*>(v), sizeof v);
      if (with_color) out.append(reinterpret_cast<const char*>(rgb), 3);
    }
  }
  return out;
}

Status write_ply(const std::string& path, std::span<const OrientedPoint> points, PlyFormat format,
                 bool with_color) {
  const std::string bytes = encode_ply(points, format, with_color);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Error::make(Err::io, "cannot create '%s'", path.c_str());
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out) return Error::make(Err::io, "write failed on '%s'", path.c_str());
  return ok_status();
}

}  // namespace magpie::pc
