#include "boards/emulator/can_drives.hpp"

namespace magpie::emu {

using hal::canopen::NmtCommand;
using hal::canopen::NmtState;

Status EmuCanDrives::attach(hal::MemoryCanEnd& bus, const hal::CanNodesDesc& nodes) {
  if (nodes.count > hal::canopen::HeartbeatMonitor::kMaxNodes)
    return Error::make(Err::config, "emulator: %d CAN drives, at most %d", nodes.count,
                       hal::canopen::HeartbeatMonitor::kMaxNodes);
  bus_ = &bus;
  count_ = nodes.count;
  heartbeat_ms_ = nodes.heartbeat_ms;
  for (int i = 0; i < count_; ++i) nodes_[i] = Node{nodes.nodes[i].id};
  return bus.subscribe(hal::canopen::kNmtId, 0x7FF, &EmuCanDrives::on_nmt, this);
}

void EmuCanDrives::on_nmt(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<EmuCanDrives*>(ctx);
  const auto req = hal::canopen::parse_nmt(f);
  if (!req) return;
  for (int i = 0; i < self->count_; ++i) {
    Node& n = self->nodes_[i];
    if ((req->node != 0 && req->node != n.id) || n.id == self->silent_node_) continue;
    switch (req->cs) {
      case NmtCommand::start: n.state = NmtState::operational; break;
      case NmtCommand::stop: n.state = NmtState::stopped; break;
      case NmtCommand::enter_pre_operational: n.state = NmtState::pre_operational; break;
      case NmtCommand::reset_node:
      case NmtCommand::reset_communication:
        n.state = NmtState::boot_up;
        n.booted = false;  // boots again: a boot-up message, then pre-operational
        break;
    }
  }
}

void EmuCanDrives::step(std::uint64_t now_us) {
  if (bus_ == nullptr) return;
  bus_->run(0, 16);  // NMT commands from the firmware
  for (int i = 0; i < count_; ++i) {
    Node& n = nodes_[i];
    if (n.id == silent_node_) continue;
    if (!n.booted) {
      (void)bus_->send(hal::canopen::heartbeat_frame(n.id, NmtState::boot_up));
      n.booted = true;
      n.state = NmtState::pre_operational;
      n.next_beat_us = now_us + heartbeat_ms_ * 1000ull;
      continue;
    }
    if (now_us >= n.next_beat_us) {
      (void)bus_->send(hal::canopen::heartbeat_frame(n.id, n.state));
      n.next_beat_us += heartbeat_ms_ * 1000ull;
      if (n.next_beat_us <= now_us) n.next_beat_us = now_us + heartbeat_ms_ * 1000ull;
    }
  }
  bus_->run(32, 0);
}

NmtState EmuCanDrives::state_of(int node) const {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].id == node) return nodes_[i].state;
  return NmtState::stopped;
}

}  // namespace magpie::emu
