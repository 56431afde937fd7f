// A CAN frame's length on the wire, for bus load figures: its bits from start of frame to the
// end of the intermission (3 bits), with the stuff bits its own content needs (after five equal
// bits the transmitter inserts one of the other value, from start of frame to the end of the
// CRC), and the worst case any content of its length could need.
#pragma once
#include <cstdint>

#include "hal/can.hpp"

namespace magpie::hal {

// Exact: the frame's own bits (CRC-15 computed), stuffing counted.
std::uint32_t can_frame_bits(const CanFrame& f);
// Worst case for its id format and data length: 47 + 8n bits and (33 + 8n) / 4 stuff bits
// (11-bit ids; 67 + 8n and (53 + 8n) / 4 for 29-bit ones), rounded down.
std::uint32_t can_frame_bits_worst(const CanFrame& f);

// CRC-15/CAN (polynomial 0x4599, initial 0) of whole bytes, most significant bit first: the
// check any implementation must pass ("123456789" gives 0x059E).
std::uint16_t can_crc15(const std::uint8_t* bytes, int n);

}  // namespace magpie::hal
