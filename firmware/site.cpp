#include "firmware/site.hpp"

#include <cmath>

namespace magpie::fw {
namespace {

Result<Vec2> read_xy(const json::Value& obj, const char* key) {
  double v[2];
  if (!obj.find(key))
    return Error::make(Err::bad_argument, "site: line %d col %d: \"%s\" missing (need [x, y])", obj.line, obj.column, key);
  if (Status s = json::get_numbers(obj, key, v, 2); !s) return Error::make(s.code(), "site: %s", s.message());
  if (!std::isfinite(v[0]) || !std::isfinite(v[1]))
    return Error::make(Err::out_of_range, "site: line %d: \"%s\" not finite", obj.line, key);
  return Vec2(v[0], v[1]);
}

Result<double> read_positive(const json::Value& obj, const char* key, double fallback) {
  auto v = json::get_number_or(obj, key, fallback);
  if (!v) return Error::make(v.error().code, "site: %s", v.error().text);
  if (!(*v > 0))
    return Error::make(Err::out_of_range, "site: line %d col %d: \"%s\" must be > 0 (got %g)", obj.line, obj.column, key, *v);
  return *v;
}

// One box (an obstacle or the desk): its floor rectangle and height.
Status read_box(const json::Value& v, const char* where, nav::Rect& rect, double& height) {
  if (!v.is_object()) return Error::make(Err::bad_argument, "site: line %d col %d: %s must be an object", v.line, v.column, where);
  if (Status s = json::check_keys(v, {"center", "size", "yaw", "height"}, where); !s)
    return Error::make(s.code(), "site: %s", s.message());
  auto c = read_xy(v, "center");
  if (!c) return c.error();
  auto size = read_xy(v, "size");
  if (!size) return size.error();
  if (!(size->x() > 0 && size->y() > 0))
    return Error::make(Err::out_of_range, "site: line %d: %s size must be > 0", v.line, where);
  auto yaw = json::get_number_or(v, "yaw", 0.0);
  if (!yaw) return Error::make(yaw.error().code, "site: %s", yaw.error().text);
  auto h = read_positive(v, "height", 0.5);
  if (!h) return h.error();
  rect = nav::Rect{*c, 0.5 * *size, *yaw};
  height = *h;
  return {};
}

Status read_walls(const json::Value& doc, Site& site) {
  const json::Value* walls = doc.find("walls");
  if (!walls) return {};
  if (!walls->is_array()) return Error::make(Err::bad_argument, "site: line %d: \"walls\" must be an array", walls->line);
  for (const json::Value& w : walls->items) {
    if (!w.is_object()) return Error::make(Err::bad_argument, "site: line %d col %d: a wall must be an object", w.line, w.column);
    if (Status s = json::check_keys(w, {"a", "b", "thickness"}, "wall"); !s) return Error::make(s.code(), "site: %s", s.message());
    auto a = read_xy(w, "a");
    if (!a) return a.error();
    auto b = read_xy(w, "b");
    if (!b) return b.error();
    auto t = read_positive(w, "thickness", 0.1);
    if (!t) return t.error();
    if (Status s = site.map.add_wall(nav::WallSegment{*a, *b, *t}); !s)
      return Error::make(s.code(), "site: line %d: %s", w.line, s.message());
  }
  return {};
}

}  // namespace

Result<Site> parse_site(std::string_view text) {
  auto doc = json::parse(text);
  if (!doc) return Error::make(doc.error().code, "site: %s", doc.error().text);
  if (!doc->is_object()) return Error::make(Err::bad_argument, "site: the document must be an object");
  if (Status s = json::check_keys(*doc, {"walls", "boxes", "desk", "person"}, "site"); !s)
    return Error::make(s.code(), "site: %s", s.message());
  Site site;
  MAGPIE_TRY(read_walls(*doc, site));
  if (const json::Value* boxes = doc->find("boxes")) {
    if (!boxes->is_array()) return Error::make(Err::bad_argument, "site: line %d: \"boxes\" must be an array", boxes->line);
    for (const json::Value& b : boxes->items) {
      nav::Rect r;
      double h = 0;
      MAGPIE_TRY(read_box(b, "box", r, h));
      if (Status s = site.map.add_rect(r); !s) return Error::make(s.code(), "site: line %d: %s", b.line, s.message());
    }
  }
  const json::Value* desk = doc->find("desk");
  if (!desk) return Error::make(Err::bad_argument, "site: \"desk\" missing (the mission needs the desk top)");
  MAGPIE_TRY(read_box(*desk, "desk", site.desk.rect, site.desk.height));
  if (Status s = site.map.add_rect(site.desk.rect); !s) return Error::make(s.code(), "site: desk: %s", s.message());
  const json::Value* person = doc->find("person");
  if (!person) return Error::make(Err::bad_argument, "site: \"person\" missing (the mission hands the object over)");
  if (!person->is_object())
    return Error::make(Err::bad_argument, "site: line %d: \"person\" must be an object", person->line);
  if (Status s = json::check_keys(*person, {"position", "hand_height"}, "person"); !s)
    return Error::make(s.code(), "site: %s", s.message());
  auto pp = read_xy(*person, "position");
  if (!pp) return pp.error();
  site.person = *pp;
  auto hh = read_positive(*person, "hand_height", 1.0);
  if (!hh) return hh.error();
  site.person_hand_height = *hh;
  site.loaded = true;
  return site;
}

}  // namespace magpie::fw
