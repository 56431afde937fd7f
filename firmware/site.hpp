// The site map the robot is GIVEN (as in the paper): walls, box obstacles (the desk among
// them), the desk top height and where the person waits. Read once from Storage "site.json";
// the firmware never looks at the emulator's world. Only the object's position comes later,
// with `mission start`.
//
// site.json:
//   {"walls": [{"a": [x, y], "b": [x, y], "thickness": t}, ...],
//    "boxes": [{"center": [x, y], "size": [sx, sy], "yaw": r, "height": h}, ...],
//    "desk":  {"center": [x, y], "size": [sx, sy], "yaw": r, "height": h},
//    "person": {"position": [x, y], "hand_height": h}}
// Metres and radians, world frame, z up. The desk is added to the floor map as a box too.
#pragma once
#include <string_view>

#include "algo/core/json.hpp"
#include "algo/nav/floor_map.hpp"

namespace magpie::fw {

struct SiteDesk {
  nav::Rect rect{};
  double height = 0;  // desk top above the floor [m]
};

struct Site {
  nav::FloorMap map;
  SiteDesk desk;
  Vec2 person = Vec2::Zero();
  double person_hand_height = 1.0;
  bool loaded = false;
};

constexpr const char* kSiteFile = "site.json";

// Parses a site document; every error names the member and its line and column.
Result<Site> parse_site(std::string_view text);

}  // namespace magpie::fw
