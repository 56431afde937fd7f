#include "hal/drivers/can_bits.hpp"

namespace magpie::hal {

namespace {
// The bits stuffing applies to (start of frame to the end of the CRC), most significant first.
struct Bits {
  bool v[160] = {};
  int n = 0;
  void put(std::uint32_t value, int count) {
    for (int i = count - 1; i >= 0; --i) v[n++] = ((value >> i) & 1u) != 0;
  }
};
std::uint32_t crc15_step(std::uint32_t crc, bool bit) {
  const bool next = bit != (((crc >> 14) & 1u) != 0);
  crc = (crc << 1) & 0x7FFF;
  return next ? crc ^ 0x4599 : crc;
}
}  // namespace

std::uint16_t can_crc15(const std::uint8_t* bytes, int n) {
  std::uint32_t crc = 0;
  for (int i = 0; i < n; ++i)
    for (int k = 7; k >= 0; --k) crc = crc15_step(crc, ((bytes[i] >> k) & 1u) != 0);
  return static_cast<std::uint16_t>(crc);
}

std::uint32_t can_frame_bits(const CanFrame& f) {
  const int n = f.rtr ? 0 : (f.dlc > 8 ? 8 : f.dlc);
  Bits b;
  b.put(0, 1);  // start of frame (dominant)
  if (f.extended) {
    b.put((f.id >> 18) & 0x7FF, 11);
    b.put(1, 1);  // SRR
    b.put(1, 1);  // IDE
    b.put(f.id & 0x3FFFF, 18);
    b.put(f.rtr ? 1 : 0, 1);
    b.put(0, 2);  // r1, r0
  } else {
    b.put(f.id & 0x7FF, 11);
    b.put(f.rtr ? 1 : 0, 1);
    b.put(0, 2);  // IDE, r0
  }
  b.put(f.dlc & 0xF, 4);
  for (int i = 0; i < n; ++i) b.put(f.data[i], 8);
  std::uint32_t crc = 0;  // CRC-15, polynomial 0x4599
  for (int i = 0; i < b.n; ++i) crc = crc15_step(crc, b.v[i]);
  b.put(crc, 15);
  int stuffed = 0, run = 0;
  bool last = false;
  for (int i = 0; i < b.n; ++i) {
    if (i > 0 && b.v[i] == last) {
      ++run;
    } else {
      run = 1;
      last = b.v[i];
    }
    if (run == 5) {  // a stuff bit of the other value, which starts the next run
      ++stuffed;
      last = !last;
      run = 1;
    }
  }
  // CRC delimiter, ACK slot and delimiter, end of frame (7), intermission (3).
  return static_cast<std::uint32_t>(b.n + stuffed + 13);
}

std::uint32_t can_frame_bits_worst(const CanFrame& f) {
  const std::uint32_t n = f.rtr ? 0 : (f.dlc > 8 ? 8 : f.dlc);
  if (f.extended) return 67 + 8 * n + (53 + 8 * n) / 4;
  return 47 + 8 * n + (33 + 8 * n) / 4;
}

}  // namespace magpie::hal
