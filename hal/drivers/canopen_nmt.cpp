#include "hal/drivers/canopen_nmt.hpp"

namespace magpie::hal::canopen {

const char* nmt_state_name(NmtState s) {
  switch (s) {
    case NmtState::boot_up: return "boot_up";
    case NmtState::stopped: return "stopped";
    case NmtState::operational: return "operational";
    case NmtState::pre_operational: return "pre_operational";
  }
  return "?";
}

CanFrame nmt_frame(NmtCommand cs, std::uint8_t node) {
  CanFrame f;
  f.id = kNmtId;
  f.dlc = 2;
  f.data[0] = static_cast<std::uint8_t>(cs);
  f.data[1] = node;
  return f;
}

CanFrame heartbeat_frame(std::uint8_t node, NmtState s) {
  CanFrame f;
  f.id = kHeartbeatBase + node;
  f.dlc = 1;
  f.data[0] = static_cast<std::uint8_t>(s);
  return f;
}

std::optional<Heartbeat> parse_heartbeat(const CanFrame& f) {
  if (f.extended || f.rtr || f.dlc != 1 || f.id <= kHeartbeatBase || f.id > kHeartbeatBase + 127) return std::nullopt;
  const auto s = static_cast<NmtState>(f.data[0]);
  if (s != NmtState::boot_up && s != NmtState::stopped && s != NmtState::operational && s != NmtState::pre_operational)
    return std::nullopt;
  return Heartbeat{static_cast<std::uint8_t>(f.id - kHeartbeatBase), s};
}

std::optional<NmtRequest> parse_nmt(const CanFrame& f) {
  if (f.extended || f.rtr || f.id != kNmtId || f.dlc != 2 || f.data[1] > 127) return std::nullopt;
  const auto cs = static_cast<NmtCommand>(f.data[0]);
  switch (cs) {
    case NmtCommand::start:
    case NmtCommand::stop:
    case NmtCommand::enter_pre_operational:
    case NmtCommand::reset_node:
    case NmtCommand::reset_communication: return NmtRequest{cs, f.data[1]};
  }
  return std::nullopt;
}

Status HeartbeatMonitor::attach(CanBus& bus, const CanNodesDesc& nodes, std::uint64_t now_us, int bus_index) {
  if (nodes.count > kMaxNodes) return Error::make(Err::config, "can: %d drive nodes, at most %d", nodes.count, kMaxNodes);
  if (nodes.timeout_ms <= nodes.heartbeat_ms)
    return Error::make(Err::config, "can: heartbeat timeout %u ms must exceed the producer time %u ms", nodes.timeout_ms,
                       nodes.heartbeat_ms);
  int n = 0;
  for (int i = 0; i < nodes.count; ++i) {
    if (nodes.nodes[i].id < 1 || nodes.nodes[i].id > 127)
      return Error::make(Err::config, "can: node '%s' id %d outside 1..127", nodes.nodes[i].name, nodes.nodes[i].id);
    if (bus_index >= 0 && nodes.nodes[i].bus != bus_index) continue;
    nodes_[n] = Node{};
    nodes_[n].desc = nodes.nodes[i];
    ++n;
  }
  count_ = n;
  timeout_ms_ = nodes.timeout_ms;
  started_us_ = now_us_ = now_us;
  return bus.subscribe(kHeartbeatBase, 0x780, &HeartbeatMonitor::on_frame, this);
}

void HeartbeatMonitor::on_frame(void* ctx, const CanFrame& f) {
  auto* m = static_cast<HeartbeatMonitor*>(ctx);
  const auto hb = parse_heartbeat(f);
  if (!hb) {
    ++m->unknown_;
    return;
  }
  for (int i = 0; i < m->count_; ++i) {
    Node& n = m->nodes_[i];
    if (n.desc.id != hb->node) continue;
    n.state = hb->state;
    n.needs_start = hb->state == NmtState::boot_up || hb->state == NmtState::pre_operational;
    n.heard = true;
    n.last_us = m->now_us_;
    ++n.beats;
    return;
  }
  ++m->unknown_;  // a node the board does not list
}

std::optional<int> HeartbeatMonitor::take_needs_start() {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].needs_start) {
      nodes_[i].needs_start = false;
      return i;
    }
  return std::nullopt;
}

std::optional<HeartbeatMonitor::Change> HeartbeatMonitor::check(std::uint64_t now_us) {
  now_us_ = now_us;
  const std::uint64_t timeout_us = static_cast<std::uint64_t>(timeout_ms_) * 1000;
  for (int i = 0; i < count_; ++i) {
    Node& n = nodes_[i];
    const std::uint64_t since = n.heard ? n.last_us : started_us_;
    const bool quiet = now_us - since > timeout_us;
    if (quiet && !n.silent) {
      n.silent = true;
      ++n.silences;
      return Change{i, true};
    }
    if (!quiet && n.silent) {
      n.silent = false;
      return Change{i, false};
    }
  }
  return std::nullopt;
}

}  // namespace magpie::hal::canopen
