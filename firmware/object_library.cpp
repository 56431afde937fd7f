#include "firmware/object_library.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "algo/core/json.hpp"
#include "algo/pointcloud/ply_io.hpp"

namespace magpie::fw {
namespace {

constexpr const char* kIndex = "library.json";
constexpr const char* kBackup = "library.bak.json";

void model_name(const char* id, char* out, std::size_t n) { std::snprintf(out, n, "lib-%s.ply", id); }
void grasps_name(const char* id, char* out, std::size_t n) { std::snprintf(out, n, "lib-%s-grasps.json", id); }

std::string index_json(const LibraryEntry* entries, int n, int next_id) {
  std::string out;
  json::Writer w(out);
  w.begin_object().key("version").value(1).key("next_id").value(next_id).key("entries").begin_array();
  for (int i = 0; i < n; ++i) {
    const LibraryEntry& e = entries[i];
    double h[kHistBins];
    for (int k = 0; k < kHistBins; ++k) h[k] = e.look.hist[static_cast<std::size_t>(k)];
    w.begin_object().key("id").value(e.id).key("stored_us").value(static_cast<long long>(e.stored_us));
    w.key("position").numbers(e.position.data(), 3).key("dims").numbers(e.dims.data(), 3);
    w.key("points").value(e.points).key("grasps").value(e.grasps).key("mass").value(e.mass).key("mass_weighed").value(e.weighed);
    w.key("hist_pixels").value(e.look.pixels);
    w.key("hist").numbers(h, kHistBins).end_object();
  }
  w.end_array().end_object();
  out += '\n';
  return out;
}

Status parse_index(std::string_view text, LibraryEntry* entries, int& n, int& next_id) {
  auto doc = json::parse(text);
  if (!doc) return doc.error();
  MAGPIE_TRY(json::check_keys(*doc, {"version", "next_id", "entries"}, "library index"));
  auto version = json::get_number(*doc, "version");
  if (!version) return version.error();
  if (*version != 1) return Error::make(Err::corrupt_data, "library index version %g (expected 1)", *version);
  auto next = json::get_number(*doc, "next_id");
  if (!next) return next.error();
  const json::Value* list = doc->find("entries");
  if (!list || !list->is_array()) return Error::make(Err::corrupt_data, "library index: \"entries\" must be an array");
  if (list->size() > static_cast<std::size_t>(kMaxLibraryEntries))
    return Error::make(Err::corrupt_data, "library index: %zu entries (at most %d)", list->size(), kMaxLibraryEntries);
  int count = 0;
  for (const json::Value& v : list->items) {
    LibraryEntry e;
    auto id = json::get_string(v, "id");
    if (!id) return id.error();
    if (id->empty() || id->size() >= sizeof e.id || id->find_first_of("/.") != std::string::npos)
      return Error::make(Err::corrupt_data, "library index line %d: bad id", v.line);
    std::memcpy(e.id, id->c_str(), id->size() + 1);
    auto t = json::get_number(v, "stored_us");
    if (!t) return t.error();
    e.stored_us = static_cast<std::uint64_t>(std::max(0.0, *t));
    MAGPIE_TRY(json::get_numbers(v, "position", e.position.data(), 3));
    MAGPIE_TRY(json::get_numbers(v, "dims", e.dims.data(), 3));
    auto pts = json::get_number(v, "points");
    if (!pts) return pts.error();
    auto gr = json::get_number(v, "grasps");
    if (!gr) return gr.error();
    auto px = json::get_number_or(v, "hist_pixels", 0);
    if (!px) return px.error();
    // Entries stored before the mass was kept: unknown (0).
    auto kg = json::get_number_or(v, "mass", 0);
    if (!kg) return kg.error();
    if (!(*kg >= 0 && *kg < 1000)) return Error::make(Err::corrupt_data, "library index line %d: mass %g", v.line, *kg);
    auto weighed = json::get_bool_or(v, "mass_weighed", false);
    if (!weighed) return weighed.error();
    e.mass = *kg;
    e.weighed = *weighed;
    e.points = static_cast<int>(*pts);
    e.grasps = static_cast<int>(*gr);
    e.look.pixels = static_cast<int>(*px);
    double h[kHistBins];
    MAGPIE_TRY(json::get_numbers(v, "hist", h, kHistBins));
    for (int k = 0; k < kHistBins; ++k) e.look.hist[static_cast<std::size_t>(k)] = static_cast<float>(h[k]);
    entries[count++] = e;
  }
  n = count;
  next_id = static_cast<int>(*next);
  return {};
}

}  // namespace

// ---- appearance -----------------------------------------------------------------------------
Appearance appearance_of(const std::uint8_t* rgb, int width, int height, double cx, double cy, int half) {
  Appearance a;
  const int x0 = std::max(0, static_cast<int>(cx) - half), x1 = std::min(width - 1, static_cast<int>(cx) + half);
  const int y0 = std::max(0, static_cast<int>(cy) - half), y1 = std::min(height - 1, static_cast<int>(cy) + half);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const std::uint8_t* p = rgb + (static_cast<std::size_t>(y) * width + x) * 3;
      const int mx = std::max({p[0], p[1], p[2]}), mn = std::min({p[0], p[1], p[2]});
      if (mx < 30) continue;  // too dark for a hue
      const double d = mx - mn;
      double hue = 0;
      if (d > 0) {
        if (mx == p[0]) hue = std::fmod((p[1] - p[2]) / d + 6.0, 6.0);
        else if (mx == p[1]) hue = (p[2] - p[0]) / d + 2.0;
        else hue = (p[0] - p[1]) / d + 4.0;
      }
      const double sat = d / mx;
      const int hb = std::min(7, static_cast<int>(hue / 6.0 * 8.0));
      const int sb = std::min(3, static_cast<int>(sat * 4.0));
      a.hist[static_cast<std::size_t>(hb * 4 + sb)] += 1.0f;
      ++a.pixels;
    }
  if (a.pixels > 0)
    for (float& h : a.hist) h /= static_cast<float>(a.pixels);
  return a;
}

double appearance_similarity(const Appearance& a, const Appearance& b) {
  if (a.pixels == 0 || b.pixels == 0) return 0;
  double s = 0;
  for (int k = 0; k < kHistBins; ++k) s += std::min(a.hist[static_cast<std::size_t>(k)], b.hist[static_cast<std::size_t>(k)]);
  return s;
}

// ---- serialisation --------------------------------------------------------------------------
Status check_export_name(const char* name) {
  const std::string_view n(name);
  if (n.size() < 5 || n.substr(n.size() - 4) != ".ply")
    return Error::make(Err::bad_argument, "export: '%s' must name a .ply file", name);
  if (n == kIndex || n == kBackup || n.substr(0, 4) == "lib-")
    return Error::make(Err::bad_argument, "export: '%s' is one of the object library's files", name);
  return {};
}

std::string points_to_ply(std::span<const pc::OrientedPoint> points) {
  return pc::encode_ply(points, pc::PlyFormat::binary_little_endian, true);
}

std::string grasps_to_json_text(std::span<const grasp::Grasp> grasps) {
  std::string out;
  json::Writer w(out);
  w.begin_object().key("version").value(1).key("frame").value("world").key("score_order").value("ascending");
  w.key("grasps").begin_array();
  int rank = 1;
  for (const grasp::Grasp& g : grasps) {
    const double base[3] = {g.base.x, g.base.y, g.base.yaw};
    w.begin_object().key("rank").value(rank++).key("center").numbers(g.center.data(), 3);
    w.key("approach").numbers(g.approach.data(), 3).key("closing").numbers(g.closing.data(), 3);
    w.key("width").value(g.width).key("score").value(g.F).key("F1").value(g.F1).key("F2").value(g.F2).key("F3").value(g.F3);
    w.key("hold_mass").value(g.hold_mass);
    w.key("base_pose").numbers(base, 3).key("joints").numbers(g.joints.data(), g.joints.size()).end_object();
  }
  w.end_array().end_object();
  out += '\n';
  return out;
}

Result<std::vector<grasp::Grasp>> parse_grasps_json(std::string_view text) {
  auto doc = json::parse(text);
  if (!doc) return doc.error();
  const json::Value* list = doc->find("grasps");
  if (!list || !list->is_array()) return Error::make(Err::corrupt_data, "grasps: \"grasps\" must be an array");
  std::vector<grasp::Grasp> out;
  for (const json::Value& v : list->items) {
    grasp::Grasp g;
    MAGPIE_TRY(json::get_numbers(v, "center", g.center.data(), 3));
    MAGPIE_TRY(json::get_numbers(v, "approach", g.approach.data(), 3));
    MAGPIE_TRY(json::get_numbers(v, "closing", g.closing.data(), 3));
    double base[3];
    MAGPIE_TRY(json::get_numbers(v, "base_pose", base, 3));
    g.base = Pose2{base[0], base[1], base[2]};
    MAGPIE_TRY(json::get_numbers(v, "joints", g.joints.data(), g.joints.size()));
    auto w = json::get_number(v, "width");
    if (!w) return w.error();
    g.width = *w;
    auto f = json::get_number_or(v, "score", 0);
    if (!f) return f.error();
    g.F = *f;
    auto hold = json::get_number_or(v, "hold_mass", 0);  // 0: not known (a file without it)
    if (!hold) return hold.error();
    if (!(*hold >= 0)) return Error::make(Err::corrupt_data, "grasps: hold_mass %g", *hold);
    g.hold_mass = *hold;
    out.push_back(g);
  }
  return out;
}

// ---- library --------------------------------------------------------------------------------
Status ObjectLibrary::load(const hal::Storage& st) {
  count_ = 0;
  next_id_ = 1;
  if (!st.exists(kIndex) && !st.exists(kBackup)) {
    std::snprintf(note_, sizeof note_, "empty (no %s)", kIndex);
    return {};
  }
  Error first;
  for (const char* name : {kIndex, kBackup}) {
    auto text = st.read(name);
    Status s = text ? parse_index(*text, entries_, count_, next_id_) : Status(text.error());
    if (s) {
      if (name == kIndex) std::snprintf(note_, sizeof note_, "%s", kIndex);
      else std::snprintf(note_, sizeof note_, "%s (index unreadable: %.80s)", kBackup, first.text);
      return {};
    }
    count_ = 0;
    next_id_ = 1;
    if (name == kIndex) first = s.error();
  }
  std::snprintf(note_, sizeof note_, "unreadable: %.100s", first.text);
  return Error::make(Err::corrupt_data, "library: index and backup unreadable (%s)", first.text);
}

const LibraryEntry* ObjectLibrary::find(std::string_view id) const {
  for (int i = 0; i < count_; ++i)
    if (id == entries_[i].id) return &entries_[i];
  return nullptr;
}

const LibraryEntry* ObjectLibrary::match(const Vec3& position, const Appearance& look, double* similarity) const {
  const LibraryEntry* best = nullptr;
  double best_s = kMatchSimilarity;
  for (int i = 0; i < count_; ++i) {
    const LibraryEntry& e = entries_[i];
    if ((e.position.head<2>() - position.head<2>()).norm() > kMatchDistance) continue;
    const double s = appearance_similarity(e.look, look);
    if (s >= best_s) best_s = s, best = &e;
  }
  if (similarity) *similarity = best ? best_s : 0;
  return best;
}

Status ObjectLibrary::write_index(hal::Storage& st, const LibraryEntry* entries, int n, int next_id) {
  // The current index becomes the backup first: if the new index is cut off, the old one is
  // still in place anyway (write_atomic); if it is later corrupted, the backup has it.
  if (auto cur = st.read(kIndex)) MAGPIE_TRY(st.write_atomic(kBackup, cur->data(), cur->size()));
  const std::string text = index_json(entries, n, next_id);
  return st.write_atomic(kIndex, text.data(), text.size());
}

Result<const LibraryEntry*> ObjectLibrary::store(hal::Storage& st, const Vec3& position, const Appearance& look,
                                                 std::span<const pc::OrientedPoint> points,
                                                 std::span<const grasp::Grasp> grasps, std::uint64_t now_us,
                                                 double mass, bool weighed) {
  if (count_ >= kMaxLibraryEntries)
    return Error::make(Err::pool_exhausted, "library full (%d entries): forget one first", kMaxLibraryEntries);
  LibraryEntry e;
  std::snprintf(e.id, sizeof e.id, "obj%d", next_id_);
  e.stored_us = now_us;
  e.position = position;
  e.look = look;
  e.points = static_cast<int>(points.size());
  e.grasps = static_cast<int>(grasps.size());
  e.mass = mass;
  e.weighed = weighed;
  if (!points.empty()) {
    Eigen::Vector3f lo(points[0].x, points[0].y, points[0].z), hi = lo;
    for (const auto& p : points) {
      const Eigen::Vector3f v(p.x, p.y, p.z);
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    e.dims = (hi - lo).cast<double>();
  }
  char name[48];
  const std::string ply = points_to_ply(points);
  model_name(e.id, name, sizeof name);
  MAGPIE_TRY(st.write_atomic(name, ply.data(), ply.size()));
  const std::string gj = grasps_to_json_text(grasps);
  grasps_name(e.id, name, sizeof name);
  MAGPIE_TRY(st.write_atomic(name, gj.data(), gj.size()));
  LibraryEntry next[kMaxLibraryEntries];
  std::copy(entries_, entries_ + count_, next);
  next[count_] = e;
  MAGPIE_TRY(write_index(st, next, count_ + 1, next_id_ + 1));
  entries_[count_++] = e;
  ++next_id_;
  std::snprintf(note_, sizeof note_, "%s", kIndex);
  return &entries_[count_ - 1];
}

Status ObjectLibrary::forget(hal::Storage& st, std::string_view id) {
  const LibraryEntry* e = find(id);
  if (!e) return Error::make(Err::not_found, "library: no entry '%.*s'", static_cast<int>(id.size()), id.data());
  const int idx = static_cast<int>(e - entries_);
  LibraryEntry next[kMaxLibraryEntries];
  int n = 0;
  for (int i = 0; i < count_; ++i)
    if (i != idx) next[n++] = entries_[i];
  char model[48], grasps[48];
  model_name(e->id, model, sizeof model);
  grasps_name(e->id, grasps, sizeof grasps);
  MAGPIE_TRY(write_index(st, next, n, next_id_));
  // The index no longer names them; a failed removal only leaves an orphan file.
  (void)st.remove(model);
  (void)st.remove(grasps);
  std::copy(next, next + n, entries_);
  count_ = n;
  return {};
}

Result<pc::PointCloud> ObjectLibrary::load_model(const hal::Storage& st, const LibraryEntry& e) const {
  char name[48];
  model_name(e.id, name, sizeof name);
  auto bytes = st.read(name);
  if (!bytes) return bytes.error();
  auto cloud = pc::parse_ply(std::span<const char>(bytes->data(), bytes->size()), name);
  if (!cloud) return cloud.error();
  if (static_cast<int>(cloud->points.size()) != e.points)
    return Error::make(Err::corrupt_data, "%s: %zu points, the index says %d", name, cloud->points.size(), e.points);
  return cloud;
}

Result<std::vector<grasp::Grasp>> ObjectLibrary::load_grasps(const hal::Storage& st, const LibraryEntry& e) const {
  char name[48];
  grasps_name(e.id, name, sizeof name);
  auto text = st.read(name);
  if (!text) return text.error();
  auto g = parse_grasps_json(*text);
  if (!g) return Error::make(g.error().code, "%s: %s", name, g.error().text);
  if (static_cast<int>(g->size()) != e.grasps)
    return Error::make(Err::corrupt_data, "%s: %zu grasps, the index says %d", name, g->size(), e.grasps);
  return g;
}

}  // namespace magpie::fw
