// The site map parser: the emulator's own export reads back, and bad files give errors that
// name what is wrong and where.
#include <catch2/catch.hpp>

#include "boards/emulator/scene.hpp"
#include "firmware/site.hpp"

using magpie::Err;
using magpie::fw::parse_site;

TEST_CASE("site: the default scene's exported map parses into walls, boxes, desk and person", "[site]") {
  const magpie::emu::Scene scene = magpie::emu::default_scene();
  auto site = parse_site(magpie::emu::site_to_json(scene));
  REQUIRE(site.ok());
  CHECK(site->map.walls() == scene.walls.size());
  CHECK(site->map.rects() == scene.obstacles.size() + 1);  // the desk is an obstacle too
  CHECK(site->desk.height == Approx(scene.desk.box.height));
  CHECK(site->desk.rect.center.x() == Approx(scene.desk.box.center.x()));
  CHECK(site->desk.rect.half.x() == Approx(0.5 * scene.desk.box.size.x()));
  CHECK(site->person.x() == Approx(scene.person.position.x()));
  CHECK(site->person_hand_height == Approx(scene.person.hand_height));
  // Inside the desk the clearance is negative; the robot's start is clear.
  CHECK(site->map.clearance(scene.desk.box.center) < 0);
  CHECK(site->map.clearance(magpie::Vec2(0, 0)) > 0.3);
}

TEST_CASE("site: bad files give clear errors", "[site]") {
  struct Bad {
    const char* text;
    Err code;
    const char* mentions;
  };
  const Bad cases[] = {
      {"", Err::syntax, "site"},
      {"{\"walls\": [], \"desk\": {\"center\": [1, 0], \"size\": [1, 1], \"height\": 0.5}", Err::syntax, "line"},
      {"[1, 2]", Err::bad_argument, "object"},
      {"{\"person\": {\"position\": [0, 0]}}", Err::bad_argument, "desk"},
      {"{\"desk\": {\"center\": [1, 0], \"size\": [1, 1], \"height\": 0.5}}", Err::bad_argument, "person"},
      {"{\"desk\": {\"center\": [1, 0], \"size\": [0, 1], \"height\": 0.5}, \"person\": {\"position\": [0, 0]}}",
       Err::out_of_range, "size"},
      {"{\"desk\": {\"center\": [1, 0], \"size\": [1, 1], \"height\": -1}, \"person\": {\"position\": [0, 0]}}",
       Err::out_of_range, "height"},
      {"{\"desk\": {\"center\": [1], \"size\": [1, 1]}, \"person\": {\"position\": [0, 0]}}", Err::bad_argument,
       "center"},
      {"{\"desks\": {}}", Err::bad_argument, "desks"},
      {"{\"walls\": [{\"a\": [0, 0]}], \"desk\": {\"center\": [1, 0], \"size\": [1, 1]}, \"person\": {\"position\": [0, 0]}}",
       Err::bad_argument, "\"b\""},
  };
  for (const Bad& b : cases) {
    INFO(b.text);
    auto s = parse_site(b.text);
    REQUIRE_FALSE(s.ok());
    CHECK(s.error().code == b.code);
    CHECK(std::string(s.error().text).find(b.mentions) != std::string::npos);
  }
}
