// The emulator's drives as CANopen nodes on its in-process bus: each boots (boot-up message),
// follows NMT commands and produces its heartbeat on the emulator clock. Motion still reaches
// the emulated arm, gripper and wheels through the HAL; only network management travels as
// frames so far. A node made silent (fault can_silent NODE) sends nothing and hears nothing.
#pragma once
#include <cstdint>

#include "hal/board.hpp"
#include "hal/drivers/canopen_nmt.hpp"
#include "hal/drivers/memory_can.hpp"

namespace magpie::emu {

class EmuCanDrives {
 public:
  Status attach(hal::MemoryCanEnd& bus, const hal::CanNodesDesc& nodes);
  // Advances to now: NMT commands received act, due heartbeats go out.
  void step(std::uint64_t now_us);
  void set_silent(int node) { silent_node_ = node; }
  hal::canopen::NmtState state_of(int node) const;

 private:
  static void on_nmt(void* ctx, const hal::CanFrame& f);
  struct Node {
    std::uint8_t id = 0;
    hal::canopen::NmtState state = hal::canopen::NmtState::boot_up;
    bool booted = false;  // sent its boot-up message
    std::uint64_t next_beat_us = 0;
  };
  hal::MemoryCanEnd* bus_ = nullptr;
  Node nodes_[hal::canopen::HeartbeatMonitor::kMaxNodes];
  int count_ = 0;
  std::uint32_t heartbeat_ms_ = 0;
  int silent_node_ = 0;
};

}  // namespace magpie::emu
