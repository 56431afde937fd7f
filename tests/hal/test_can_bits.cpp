// A CAN frame's bits on the wire (the bus load figures): the CRC-15 against its published check
// value, the exact length with stuffing between the unstuffed length and the worst case, and
// frames whose content needs the least and the most stuff bits.
#include <catch2/catch.hpp>

#include <random>

#include "hal/drivers/can_bits.hpp"

using namespace magpie::hal;

TEST_CASE("can bits: CRC-15/CAN gives its check value and a frame's length lies between unstuffed and worst case") {
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  CHECK(can_crc15(check, 9) == 0x059E);
  std::mt19937 rng(7);
  for (int k = 0; k < 2000; ++k) {
    CanFrame f;
    f.extended = (k % 5) == 0;
    f.id = rng() & (f.extended ? 0x1FFFFFFFu : 0x7FFu);
    f.dlc = static_cast<std::uint8_t>(k % 9);
    for (auto& d : f.data) d = static_cast<std::uint8_t>(rng());
    const std::uint32_t plain = (f.extended ? 67u : 47u) + 8u * f.dlc;
    INFO("frame " << k);
    CHECK(can_frame_bits(f) >= plain);
    CHECK(can_frame_bits(f) <= can_frame_bits_worst(f));
  }
  // The worst-case formula: the README's figures (11-bit ids).
  CanFrame sync;
  sync.id = 0x080;
  CHECK(can_frame_bits_worst(sync) == 55);
  CanFrame eight;
  eight.id = 0x281;
  eight.dlc = 8;
  CHECK(can_frame_bits_worst(eight) == 135);
  // Eight bytes of zeros after id 0: runs of five all the way, far more stuffing than alternating
  // bits, which need none in the data.
  CanFrame zeros;
  zeros.dlc = 8;
  CanFrame alternating = zeros;
  for (auto& d : alternating.data) d = 0x55;
  alternating.id = 0x555;
  CHECK(can_frame_bits(zeros) >= 47 + 64 + 15);
  CHECK(can_frame_bits(alternating) <= 47 + 64 + 4);  // what the CRC and DLC may need
  CHECK(can_frame_bits(zeros) > can_frame_bits(alternating));
}
