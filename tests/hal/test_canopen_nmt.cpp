// CANopen NMT and heartbeats (CiA 301): the frames, the in-process link, and the consumer
// that names a drive gone silent.
#include <catch2/catch.hpp>

#include <utility>
#include <vector>

#include "hal/drivers/canopen_nmt.hpp"
#include "hal/drivers/memory_can.hpp"

using namespace magpie;
using hal::canopen::NmtCommand;
using hal::canopen::NmtState;

TEST_CASE("canopen: NMT and heartbeat frames have the CiA 301 layout and parse back") {
  const hal::CanFrame start = hal::canopen::nmt_frame(NmtCommand::start, 0);
  CHECK(start.id == 0x000);
  CHECK(start.dlc == 2);
  CHECK(start.data[0] == 0x01);
  CHECK(start.data[1] == 0);
  const hal::CanFrame hb = hal::canopen::heartbeat_frame(5, NmtState::operational);
  CHECK(hb.id == 0x705);
  CHECK(hb.dlc == 1);
  CHECK(hb.data[0] == 0x05);
  auto p = hal::canopen::parse_heartbeat(hb);
  REQUIRE(p);
  CHECK(p->node == 5);
  CHECK(p->state == NmtState::operational);
  auto n = hal::canopen::parse_nmt(hal::canopen::nmt_frame(NmtCommand::reset_node, 9));
  REQUIRE(n);
  CHECK(n->cs == NmtCommand::reset_node);
  CHECK(n->node == 9);

  hal::CanFrame bad = hb;
  bad.data[0] = 0x33;  // no such NMT state
  CHECK_FALSE(hal::canopen::parse_heartbeat(bad));
  bad = hb;
  bad.dlc = 2;
  CHECK_FALSE(hal::canopen::parse_heartbeat(bad));
  bad = hal::canopen::heartbeat_frame(0, NmtState::operational);  // node 0 does not exist
  CHECK_FALSE(hal::canopen::parse_heartbeat(bad));
  bad = hb;
  bad.extended = true;
  CHECK_FALSE(hal::canopen::parse_heartbeat(bad));
  bad = start;
  bad.data[0] = 0x07;  // no such command
  CHECK_FALSE(hal::canopen::parse_nmt(bad));
}

TEST_CASE("memory can link: frames cross in order, a full receive queue drops and counts") {
  hal::MemoryCanLink link;
  int seen = 0, in_order = 0;
  struct Ctx {
    int* seen;
    int* in_order;
  } ctx{&seen, &in_order};
  REQUIRE(link.b()
              .subscribe(0x100, 0x700,
                         [](void* c, const hal::CanFrame& f) {
                           auto* x = static_cast<Ctx*>(c);
                           if (f.data[0] == (*x->seen & 0xFF)) ++*x->in_order;
                           ++*x->seen;
                         },
                         &ctx)
              .ok());
  for (int i = 0; i < 10; ++i) {
    hal::CanFrame f;
    f.id = 0x100 + static_cast<std::uint32_t>(i);
    f.dlc = 1;
    f.data[0] = static_cast<std::uint8_t>(i);
    REQUIRE(link.a().send(f).ok());
  }
  link.a().run(4, 0);
  link.b().run(0, 100);
  CHECK(seen == 4);
  link.a().run(100, 0);
  link.b().run(0, 100);
  CHECK(seen == 10);
  CHECK(in_order == 10);
  // The peer never reads: past its queue, frames are dropped and counted on its side.
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < hal::MemoryCanEnd::kQueue / 2; ++i) REQUIRE(link.a().send(hal::CanFrame{}).ok());
    link.a().run(hal::MemoryCanEnd::kQueue, 0);
  }
  CHECK(link.b().counters().rx_dropped == hal::MemoryCanEnd::kQueue / 2);
}

TEST_CASE("heartbeat monitor: a node that stops beating is named once, and again when it is back") {
  hal::MemoryCanLink link;
  const hal::CanNodesDesc nodes{.nodes = {{1, "joint1"}, {2, "joint2"}, {3, "gripper"}},
                                .count = 3,
                                .heartbeat_ms = 100,
                                .timeout_ms = 350};
  hal::canopen::HeartbeatMonitor m;
  REQUIRE(m.attach(link.a(), nodes, 0).ok());
  bool beating[4] = {false, true, true, false};  // node 3 never speaks
  std::vector<std::pair<int, bool>> changes;
  for (std::uint64_t t = 0; t <= 3'000'000; t += 5000) {
    if (t == 1'000'000) beating[2] = false;  // node 2 falls silent at 1 s
    if (t == 2'000'000) beating[2] = true;   // and is back at 2 s
    if (t % 100'000 == 0)
      for (std::uint8_t id = 1; id <= 3; ++id)
        if (beating[id]) REQUIRE(link.b().send(hal::canopen::heartbeat_frame(id, NmtState::operational)).ok());
    if (t == 1'500'000) REQUIRE(link.b().send(hal::canopen::heartbeat_frame(42, NmtState::operational)).ok());
    link.b().run(16, 0);
    m.set_now(t);
    link.a().run(0, 16);
    while (auto c = m.check(t)) changes.emplace_back(m.node(c->index).desc.id, c->silent);
  }
  // Node 3 (never heard) after 350 ms; node 2 after its last beat at 0.9 s + 350 ms; node 2 back at 2 s.
  REQUIRE(changes.size() == 3);
  CHECK(changes[0] == std::make_pair(3, true));
  CHECK(changes[1] == std::make_pair(2, true));
  CHECK(changes[2] == std::make_pair(2, false));
  CHECK(m.node(0).beats == 31);
  CHECK_FALSE(m.node(0).silent);
  CHECK(m.node(2).silent);
  CHECK(m.node(1).silences == 1);
  CHECK(m.unknown_heartbeats() == 1);
}

TEST_CASE("heartbeat monitor: a node table it cannot watch is a config error") {
  hal::MemoryCanLink link;
  hal::canopen::HeartbeatMonitor m;
  CHECK(m.attach(link.a(), hal::CanNodesDesc{.nodes = {{1, "a"}}, .count = 1, .heartbeat_ms = 100, .timeout_ms = 100}, 0)
            .code() == Err::config);
  CHECK(m.attach(link.a(), hal::CanNodesDesc{.nodes = {{0, "zero"}}, .count = 1, .heartbeat_ms = 100, .timeout_ms = 300}, 0)
            .code() == Err::config);
  CHECK(m.attach(link.a(), hal::CanNodesDesc{.nodes = {{1, "a"}}, .count = 13, .heartbeat_ms = 100, .timeout_ms = 300}, 0)
            .code() == Err::config);
}

TEST_CASE("heartbeat monitor: a node that boots or beats pre-operational is to be started, once per beat") {
  hal::MemoryCanLink link;
  hal::canopen::HeartbeatMonitor m;
  REQUIRE(m.attach(link.a(), hal::CanNodesDesc{.nodes = {{4, "a"}, {6, "b"}}, .count = 2, .heartbeat_ms = 100, .timeout_ms = 300}, 0)
              .ok());
  REQUIRE(link.b().send(hal::canopen::heartbeat_frame(6, NmtState::boot_up)).ok());
  REQUIRE(link.b().send(hal::canopen::heartbeat_frame(4, NmtState::operational)).ok());
  link.b().run(8, 0);
  link.a().run(0, 8);
  auto i = m.take_needs_start();
  REQUIRE(i);
  CHECK(m.node(*i).desc.id == 6);
  CHECK_FALSE(m.take_needs_start());
  REQUIRE(link.b().send(hal::canopen::heartbeat_frame(6, NmtState::pre_operational)).ok());
  link.b().run(8, 0);
  link.a().run(0, 8);
  CHECK(m.take_needs_start() == std::optional<int>(1));
}
