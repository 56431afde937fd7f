// The CiA 402 master against a scripted drive on an in-process bus: the walk to Operation
// enabled in cyclic synchronous position, fault reset, SDO abort and timeout, a silent drive,
// EMCY, and malformed PDOs, all on a simulated 5 ms tick.
#include <catch2/catch.hpp>

#include <vector>

#include "hal/drivers/cia402_master.hpp"
#include "hal/drivers/memory_can.hpp"

using namespace magpie;
using namespace magpie::hal;
using namespace magpie::hal::canopen;
using Phase = Cia402Master::Phase;

namespace {

// One drive, node 3, as the test scripts it: the table's transitions, an SDO server that
// answers, aborts or keeps quiet, a TPDO on each SYNC while it beats.
struct Rig {
  enum class Sdo { answer, abort, mute };
  MemoryCanLink link;
  HeartbeatMonitor hb;
  Cia402Master m;
  std::uint64_t now = 0;
  PowerState state = PowerState::switch_on_disabled;
  std::uint16_t last_cw = 0;
  bool stuck_fault = false;  // a fault reset does not clear it
  bool beating = true;
  Sdo sdo = Sdo::answer;
  std::int32_t position = 1234;
  std::vector<CanFrame> sdo_requests, rpdos;
  int syncs = 0;

  Rig() {
    CanNodesDesc nodes{};
    nodes.nodes[0] = CanNodeDesc{3, "joint3", 2, 1000.0};
    nodes.count = 1;
    nodes.heartbeat_ms = 100;
    nodes.timeout_ms = 350;
    REQUIRE(hb.attach(link.a(), nodes, 0).ok());
    const Cia402DriveDesc d{3, "joint3", 1000.0};
    REQUIRE(m.attach(link.a(), &d, 1, Cia402Timing{}, 0).ok());
    REQUIRE(link.b().subscribe(0, 0, &Rig::on_frame, this).ok());
  }
  static std::uint16_t sw_of(PowerState s) {
    for (const StateCode& c : kStateCodes)
      if (c.state == s) return static_cast<std::uint16_t>(c.value | 0x0200);
    return 0;
  }
  static void on_frame(void* ctx, const CanFrame& f) {
    auto* r = static_cast<Rig*>(ctx);
    if (f.id == kSyncId) {
      ++r->syncs;
      (void)r->link.b().send(tpdo1_frame(Pdo{3, sw_of(r->state), r->position}));
    } else if (f.id == kRpdo1Base + 3) {
      r->rpdos.push_back(f);
      const auto p = parse_pdo(f, kRpdo1Base);
      PowerState next = apply_controlword(r->state, p->word, r->last_cw);
      if (r->state == PowerState::fault && r->stuck_fault) next = PowerState::fault;
      r->state = next;
      r->last_cw = p->word;
      if (r->state == PowerState::operation_enabled) r->position = p->position;
    } else if (f.id == kSdoRequestBase + 3) {
      r->sdo_requests.push_back(f);
      if (r->sdo == Sdo::mute) return;
      const auto w = parse_sdo_write(f);
      (void)r->link.b().send(sdo_reply_frame(SdoReply{3, w->index, w->subindex, r->sdo == Sdo::abort, kAbortValueRange}));
    }
  }
  // One 5 ms tick: the drive's frames reach the master, it cycles, its frames reach the drive.
  void tick() {
    if (beating && now % 100000 == 0) (void)link.b().send(heartbeat_frame(3, NmtState::operational));
    link.b().run(64, 0);
    hb.set_now(now);
    link.a().run(0, 64);
    while (hb.check(now)) {
    }
    m.cycle(now, hb);
    link.a().run(64, 0);
    link.b().run(0, 64);
    now += 5000;
  }
  void run_ms(int ms) {
    for (int i = 0; i < ms / 5; ++i) tick();
  }
  const Cia402Master::Drive& d() const { return m.drive(0); }
};

}  // namespace

TEST_CASE("cia402: every statusword state decodes and the controlword table walks to operation enabled") {
  CHECK(decode_statusword(0x0000) == PowerState::not_ready);
  CHECK(decode_statusword(0x0250) == PowerState::switch_on_disabled);
  CHECK(decode_statusword(0x0231) == PowerState::ready_to_switch_on);
  CHECK(decode_statusword(0x0233) == PowerState::switched_on);
  CHECK(decode_statusword(0x1237) == PowerState::operation_enabled);
  CHECK(decode_statusword(0x0217) == PowerState::quick_stop_active);
  CHECK(decode_statusword(0x021F) == PowerState::fault_reaction_active);
  CHECK(decode_statusword(0x2218) == PowerState::fault);
  CHECK_FALSE(decode_statusword(0x0001).has_value());  // ready bit without quick-stop bit: no state
  PowerState s = PowerState::switch_on_disabled;
  std::uint16_t prev = 0;
  int steps = 0;
  while (s != PowerState::operation_enabled && steps < 10) {
    const std::uint16_t cw = walk_controlword(s);
    s = apply_controlword(s, cw, prev);
    prev = cw;
    ++steps;
  }
  CHECK(steps == 3);  // shutdown, switch on, enable operation
  CHECK(apply_controlword(PowerState::operation_enabled, kCwQuickStop, kCwEnableOperation) == PowerState::quick_stop_active);
  CHECK(apply_controlword(PowerState::fault, kCwFaultReset, kCwFaultReset) == PowerState::fault);  // no edge
  CHECK(apply_controlword(PowerState::fault, kCwFaultReset, 0) == PowerState::switch_on_disabled);
}

TEST_CASE("cia402 master: a drive is set to cyclic synchronous position and walked to operation enabled") {
  Rig r;
  r.run_ms(100);
  REQUIRE(r.sdo_requests.size() == 1);
  const CanFrame& w = r.sdo_requests[0];
  CHECK(w.dlc == 8);
  CHECK(w.data[0] == 0x2F);  // expedited download of one byte
  CHECK(w.data[1] == 0x60);
  CHECK(w.data[2] == 0x60);
  CHECK(w.data[3] == 0x00);
  CHECK(w.data[4] == kModeCsp);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().mode == kModeCsp);
  CHECK(r.state == PowerState::operation_enabled);
  std::vector<std::uint16_t> cws;
  for (const CanFrame& f : r.rpdos) {
    const std::uint16_t cw = parse_pdo(f, kRpdo1Base)->word;
    if (cws.empty() || cws.back() != cw) cws.push_back(cw);
  }
  CHECK(cws == std::vector<std::uint16_t>{kCwDisableVoltage, kCwShutdown, kCwSwitchOn, kCwEnableOperation});
  // Held where it was when enabled; then a set-point goes out in counts.
  CHECK(r.d().target == 1234);
  r.m.set_target(0, 1.5);
  r.run_ms(10);
  CHECK(r.position == 1500);
  CHECK(r.m.position(0) == Approx(1.5));
  CHECK(r.syncs >= 10);  // one SYNC per 10 ms cycle
  CHECK(r.syncs <= 11);
}

TEST_CASE("cia402 master: a drive found in fault gets a fault reset edge, and one stuck in fault fails after three") {
  Rig r;
  r.state = PowerState::fault;
  r.run_ms(150);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().resets == 1);

  Rig stuck;
  stuck.state = PowerState::fault;
  stuck.stuck_fault = true;
  stuck.run_ms(300);
  CHECK(stuck.d().phase == Phase::failed);
  CHECK(stuck.d().resets == 3);
  CHECK(std::string(stuck.d().error.text) == "drive node 3 (joint3) still in fault after 3 fault resets (EMCY 0x0000)");
  int edges = 0;
  std::uint16_t prev = 0;
  for (const CanFrame& f : stuck.rpdos) {
    const std::uint16_t cw = parse_pdo(f, kRpdo1Base)->word;
    if ((cw & kCwFaultReset) && !(prev & kCwFaultReset)) ++edges;
    prev = cw;
  }
  CHECK(edges == 3);
  CHECK(stuck.m.first_fault() == 0);
  CHECK(stuck.m.take_new_fault() == 0);
  CHECK(stuck.m.take_new_fault() == -1);  // reported once
}

TEST_CASE("cia402 master: an SDO abort of the mode write fails the drive with the abort code") {
  Rig r;
  r.sdo = Rig::Sdo::abort;
  r.run_ms(200);
  CHECK(r.d().phase == Phase::failed);
  CHECK(r.d().error.code == Err::hardware);
  CHECK(std::string(r.d().error.text) ==
        "drive node 3 (joint3) aborted SDO write 0x6060:00 = 8: 0x06090030 value range exceeded");
  CHECK(r.state == PowerState::switch_on_disabled);  // never walked on
}

TEST_CASE("cia402 master: an unanswered SDO is tried three times and then a timeout error") {
  Rig r;
  r.sdo = Rig::Sdo::mute;
  r.run_ms(250);
  CHECK(r.d().phase == Phase::set_mode);
  CHECK(r.sdo_requests.size() == 3);
  r.run_ms(200);
  CHECK(r.d().phase == Phase::failed);
  CHECK(r.d().error.code == Err::timeout);
  CHECK(std::string(r.d().error.text) == "drive node 3 (joint3): SDO write 0x6060:00 unanswered (3 tries of 100 ms)");
  CHECK(r.sdo_requests.size() == 3);
}

TEST_CASE("cia402 master: a drive that falls silent is faulted by name and enable walks it up once heard") {
  Rig r;
  r.run_ms(100);
  REQUIRE(r.d().phase == Phase::enabled);
  r.beating = false;
  r.run_ms(500);
  CHECK(r.d().phase == Phase::faulted);
  CHECK(r.d().silent);
  CHECK(std::string(r.d().error.text) == "drive node 3 (joint3) silent: no heartbeat for 350 ms");
  r.m.enable(r.now);
  r.run_ms(50);
  CHECK(r.d().phase == Phase::waiting);  // still silent: it waits
  r.beating = true;
  r.run_ms(300);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.m.first_fault() == -1);
}

TEST_CASE("cia402 master: an EMCY faults an enabled drive and its error code is kept") {
  Rig r;
  r.run_ms(100);
  REQUIRE(r.d().phase == Phase::enabled);
  (void)r.link.b().send(emcy_frame(Emcy{3, kEmcyFollowingError, 0x21}));
  r.run_ms(10);
  CHECK(r.d().phase == Phase::faulted);
  CHECK(r.d().emcy_code == kEmcyFollowingError);
  CHECK(r.d().emcy_count == 1);
  CHECK(std::string(r.d().error.text) == "drive node 3 (joint3) EMCY 0x8611 following error register 0x21");
  CHECK(r.m.take_new_fault() == 0);
  // Faulted: the master stops enabling it (disable operation) and takes no set-points.
  r.m.set_target(0, 9.0);
  r.run_ms(20);
  CHECK(parse_pdo(r.rpdos.back(), kRpdo1Base)->word == kCwSwitchOn);
  CHECK(r.position != 9000);
}

TEST_CASE("cia402 master: malformed and short PDO frames are counted and change nothing") {
  Rig r;
  r.run_ms(100);
  REQUIRE(r.d().phase == Phase::enabled);
  const auto before = r.d();
  CanFrame short_pdo = tpdo1_frame(Pdo{3, 0x0218, 777});
  short_pdo.dlc = 4;
  CanFrame rtr = tpdo1_frame(Pdo{3, 0x0218, 777});
  rtr.rtr = true;
  CanFrame bad_sw = tpdo1_frame(Pdo{3, 0x0001, 777});  // no state has this statusword
  CanFrame short_emcy = emcy_frame(Emcy{3, kEmcyOverCurrent, 1});
  short_emcy.dlc = 2;
  CanFrame short_sdo = sdo_reply_frame(SdoReply{3, kObjModeOfOperation, 0, true, kAbortNoObject});
  short_sdo.dlc = 3;
  for (const CanFrame& f : {short_pdo, rtr, bad_sw, short_emcy, short_sdo}) (void)r.link.b().send(f);
  r.link.b().run(64, 0);
  r.link.a().run(0, 64);
  CHECK(r.m.bad_frames() == 5);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().position == before.position);
  CHECK(r.d().statusword == before.statusword);
  CHECK(r.d().emcy_count == 0);
  // A well-formed PDO from a node not driven here is counted apart.
  (void)r.link.b().send(tpdo1_frame(Pdo{9, 0x0237, 5}));
  r.link.b().run(64, 0);
  r.link.a().run(0, 64);
  CHECK(r.m.unknown_frames() == 1);
  CHECK(r.d().position == before.position);
}
