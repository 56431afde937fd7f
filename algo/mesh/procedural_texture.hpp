// Deterministic "printed packaging" textures: noise, colour panels, stripes, logo discs and
// rows of text-like strokes. Every region differs (nothing tiles), so corner detectors and KLT
// find many distinct features at the wrist camera's scale. Pure code, same seed -> same image.
#pragma once
#include <cstdint>

#include "algo/image/png_io.hpp"

namespace magpie::mesh {

struct LabelStyle {
  int width = 1024, height = 1024;
  float glyph_px = 14;       // height of a text-like glyph in texels
  std::uint8_t base[3] = {230, 200, 60};    // dominant printing colour
  std::uint8_t accent[3] = {180, 30, 40};   // second colour (panels, stripes)
  std::uint8_t ink[3] = {20, 20, 30};       // text strokes
};

img::Image8 make_label_texture(const LabelStyle& style, std::uint64_t seed);

// Surfaces around the object (tile seamlessly when uvs run past 1):
img::Image8 make_wood_texture(int size, std::uint64_t seed);     // desk top: grain along u
img::Image8 make_tile_texture(int size, std::uint64_t seed);     // floor: one tile with grout
img::Image8 make_plaster_texture(int size, std::uint64_t seed);  // walls: mottled paint

}  // namespace magpie::mesh
