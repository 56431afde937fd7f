// The shared YCB objects the grasp tests plan on, with their catalogue masses. All seven fit
// the 85 mm hand somewhere (the box across its 7 cm side, the drill by its handle).
#pragma once
#include <catch2/catch.hpp>

#include <optional>
#include <string>

#include "algo/mesh/mesh.hpp"
#include "tests/support/test_data.hpp"

namespace magpie::test {

struct YcbObject {
  const char* name;
  double mass;  // [kg], YCB catalogue
};

inline constexpr YcbObject kYcbObjects[] = {{"003_cracker_box", 0.411},    {"005_tomato_soup_can", 0.349},
                                            {"006_mustard_bottle", 0.603}, {"010_potted_meat_can", 0.370},
                                            {"011_banana", 0.066},         {"013_apple", 0.068},
                                            {"035_power_drill", 0.895}};

// The object's true mesh; one missing from the shared data is reported and skipped (empty).
inline std::optional<mesh::Mesh> load_ycb(const YcbObject& o) {
  const std::string rel = std::string("ycb/") + o.name + "/textured.obj";
  if (!data_exists(rel)) {
    WARN("SKIPPED " << o.name << ": not found at " << data_path(rel));
    return std::nullopt;
  }
  auto m = mesh::load_obj(data_path(rel));
  REQUIRE(m.ok());
  return std::move(*m);
}

}  // namespace magpie::test
