// CANopen network management (CiA 301): NMT commands, heartbeats, and the heartbeat consumer
// that says which drive fell silent. COB-IDs: NMT 0x000 (cs, node), heartbeat 0x700 + node
// (one byte: the node's NMT state; 0x00 is the boot-up message).
#pragma once
#include <cstdint>
#include <optional>

#include "hal/board.hpp"
#include "hal/can.hpp"

namespace magpie::hal::canopen {

enum class NmtState : std::uint8_t { boot_up = 0x00, stopped = 0x04, operational = 0x05, pre_operational = 0x7F };
enum class NmtCommand : std::uint8_t { start = 0x01, stop = 0x02, enter_pre_operational = 0x80, reset_node = 0x81,
                                       reset_communication = 0x82 };

inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kHeartbeatBase = 0x700;

const char* nmt_state_name(NmtState s);
CanFrame nmt_frame(NmtCommand cs, std::uint8_t node /* 0: all */);
CanFrame heartbeat_frame(std::uint8_t node, NmtState s);

struct Heartbeat {
  std::uint8_t node;
  NmtState state;
};
// A well-formed heartbeat (11-bit id 0x701-0x77F, one byte, a known state), else nothing.
std::optional<Heartbeat> parse_heartbeat(const CanFrame& f);
struct NmtRequest {
  NmtCommand cs;
  std::uint8_t node;
};
std::optional<NmtRequest> parse_nmt(const CanFrame& f);

// Watches the heartbeats of the board's drives. A node is silent once no heartbeat came for
// the consumer time (counted from the start for a node never heard).
class HeartbeatMonitor {
 public:
  static constexpr int kMaxNodes = 12;
  struct Node {
    CanNodeDesc desc;
    NmtState state = NmtState::boot_up;
    bool heard = false;
    bool silent = false;
    std::uint64_t last_us = 0;
    std::uint32_t beats = 0;
    std::uint32_t silences = 0;  // times it fell silent
    bool needs_start = false;    // booted or pre-operational: the master should start it
  };
  struct Change {
    int index;    // into nodes()
    bool silent;  // true: fell silent; false: heard again
  };

  // The nodes of `nodes` on drive bus `bus_index` (CanNodeDesc::bus; -1: all of them).
  Status attach(CanBus& bus, const CanNodesDesc& nodes, std::uint64_t now_us, int bus_index = -1);
  // The time heartbeats delivered from now on arrive at: call before running the bus.
  void set_now(std::uint64_t now_us) { now_us_ = now_us; }
  // At most one change per call (the caller reports each; more follow on the next calls).
  std::optional<Change> check(std::uint64_t now_us);
  // A node that announced boot-up or beats pre-operational, once per such heartbeat (the
  // master answers with NMT start): its index, or nothing.
  std::optional<int> take_needs_start();
  int count() const { return count_; }
  const Node& node(int i) const { return nodes_[i]; }
  std::uint32_t unknown_heartbeats() const { return unknown_; }
  std::uint32_t timeout_ms() const { return timeout_ms_; }

 private:
  static void on_frame(void* ctx, const CanFrame& f);
  Node nodes_[kMaxNodes];
  int count_ = 0;
  std::uint32_t timeout_ms_ = 0;
  std::uint64_t started_us_ = 0, now_us_ = 0;
  std::uint32_t unknown_ = 0;
};

}  // namespace magpie::hal::canopen
