// The CiA 402 master against a scripted drive on an in-process bus: the walk to Operation
// enabled in cyclic synchronous position (the mode in RPDO1, checked in the mode display),
// fault reset, a drive that does not show mode 8, a silent drive, EMCY, the velocity it
// reports, malformed PDOs, and joint torque (rated and max torque by SDO upload, torque actual
// in TPDO3 while wanted; SDO aborts, timeouts, readings out of range), all on a simulated 5 ms
// tick.
#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "hal/drivers/cia402_master.hpp"
#include "hal/drivers/memory_can.hpp"

using namespace magpie;
using namespace magpie::hal;
using namespace magpie::hal::canopen;
using Phase = Cia402Master::Phase;

namespace {

// One drive, node 3, as the test scripts it: the table's transitions, a mode display that
// follows RPDO1's mode (or stays where the test put it), TPDO1 and TPDO2 on each SYNC while it
// beats; an SDO server for its rated torque 0x6076, max torque 0x6072 and TPDO3's COB-ID 0x1802
// sub 1 (an object can be made to abort, or every request to go unanswered), and TPDO3 (torque
// actual) on each SYNC while valid.
struct Rig {
  MemoryCanLink link;
  HeartbeatMonitor hb;
  Cia402Master m;
  std::uint64_t now = 0;
  PowerState state = PowerState::switch_on_disabled;
  std::uint16_t last_cw = 0;
  bool stuck_fault = false;  // a fault reset does not clear it
  bool beating = true;
  bool takes_mode = true;  // the display follows RPDO1's mode
  bool sends_tpdo2 = true;
  std::int8_t mode = kModeNone;  // modes of operation display
  std::int32_t position = 1234;
  std::int32_t velocity = 0;
  std::vector<CanFrame> sdo_requests, rpdo1s, rpdo2s;
  int syncs = 0;
  bool answers_sdo = true;
  std::uint16_t abort_index = 0;  // an SDO transfer of this object is aborted: object does not exist
  std::uint32_t rated = 50000;    // 0x6076 [mN m]
  std::uint32_t max_torque = 3000;
  bool tpdo3 = false;             // made valid by the master
  bool sends_tpdo3 = true;
  std::int16_t torque = 0;        // torque actual [per thousand of rated]
  int tpdo3s = 0;
  bool max_writable = false;      // 0x6072 takes downloads (the gripper's force limit)

  explicit Rig(const Cia402DriveDesc& d = Cia402DriveDesc{3, "joint3", 1000.0}) {
    CanNodesDesc nodes{};
    nodes.nodes[0] = CanNodeDesc{3, "joint3", 2, 1000.0};
    nodes.count = 1;
    nodes.heartbeat_ms = 100;
    nodes.timeout_ms = 350;
    REQUIRE(hb.attach(link.a(), nodes, 0).ok());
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
      (void)r->link.b().send(tpdo1_frame(StatusPdo{3, sw_of(r->state), r->mode}));
      if (r->sends_tpdo2) (void)r->link.b().send(tpdo2_frame(ActualPdo{3, r->position, r->velocity}));
      if (r->tpdo3 && r->sends_tpdo3) {
        (void)r->link.b().send(tpdo3_frame(TorquePdo{3, r->torque}));
        ++r->tpdo3s;
      }
    } else if (f.id == kRpdo1Base + 3) {
      r->rpdo1s.push_back(f);
      const auto p = parse_rpdo1(f);
      REQUIRE(p.has_value());
      if (r->takes_mode) r->mode = p->mode;
      PowerState next = apply_controlword(r->state, p->controlword, r->last_cw);
      if (r->state == PowerState::fault && r->stuck_fault) next = PowerState::fault;
      r->state = next;
      r->last_cw = p->controlword;
    } else if (f.id == kRpdo2Base + 3) {
      r->rpdo2s.push_back(f);
      const auto p = parse_rpdo2(f);
      REQUIRE(p.has_value());
      if (r->state == PowerState::operation_enabled) r->position = p->target;
    } else if (f.id == kSdoRequestBase + 3) {
      r->sdo_requests.push_back(f);
      if (r->answers_sdo) (void)r->link.b().send(r->sdo_answer(f));
    }
  }
  CanFrame sdo_answer(const CanFrame& f) {
    SdoReply a{3, static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8)), f.data[3], true, kAbortNoObject};
    if (a.index == abort_index) return sdo_reply_frame(a);
    if (parse_sdo_read(f)) {
      a.upload = true;
      a.abort = false;
      if (a.index == kObjRatedTorque) {
        a.value = rated;
        a.size = 4;
      } else if (a.index == kObjMaxTorque) {
        a.value = max_torque;
        a.size = 2;
      } else {
        a.abort = true;
      }
    } else if (const auto w = parse_sdo_write(f); w && w->index == kObjTpdo3Comm && w->subindex == 1) {
      a.abort = false;
      tpdo3 = (w->value & kPdoInvalid) == 0;
    } else if (w && w->index == kObjMaxTorque && w->subindex == 0 && max_writable && w->size == 2) {
      a.abort = false;
      max_torque = w->value;
    }
    return sdo_reply_frame(a);
  }
  // SDO requests sent for the object: uploads (reads) or downloads (writes, with their values).
  int sdo_reads(std::uint16_t index) const {
    int n = 0;
    for (const CanFrame& f : sdo_requests)
      if (auto u = parse_sdo_read(f); u && u->index == index) ++n;
    return n;
  }
  std::vector<std::uint32_t> sdo_writes(std::uint16_t index) const {
    std::vector<std::uint32_t> v;
    for (const CanFrame& f : sdo_requests)
      if (auto w = parse_sdo_write(f); w && w->index == index) v.push_back(w->value);
    return v;
  }
  std::uint16_t cw_sent(std::size_t k) const { return parse_rpdo1(rpdo1s[k])->controlword; }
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
  // Up, enabled, torque wanted and given: true once the master has a reading of `t` per mille.
  bool streaming(std::int16_t t) {
    torque = t;
    m.want_torque(true);
    run_ms(200);
    double nm = 0;
    return m.torque(0, nm);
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

TEST_CASE("cia402: the PDO map frames carry their objects at their COB-IDs and lengths") {
  const CanFrame r1 = rpdo1_frame(ControlPdo{3, 0x010F, kModeCsp});
  CHECK(r1.id == 0x203);
  CHECK(r1.dlc == 3);
  CHECK(std::vector<int>(r1.data, r1.data + 3) == std::vector<int>{0x0F, 0x01, 8});
  const CanFrame r2 = rpdo2_frame(TargetPdo{3, -2});
  CHECK(r2.id == 0x303);
  CHECK(r2.dlc == 4);
  CHECK(std::vector<int>(r2.data, r2.data + 4) == std::vector<int>{0xFE, 0xFF, 0xFF, 0xFF});
  const CanFrame t1 = tpdo1_frame(StatusPdo{3, 0x1237, -1});
  CHECK(t1.id == 0x183);
  CHECK(t1.dlc == 3);
  CHECK(std::vector<int>(t1.data, t1.data + 3) == std::vector<int>{0x37, 0x12, 0xFF});
  const CanFrame t2 = tpdo2_frame(ActualPdo{3, 0x01020304, -300});
  CHECK(t2.id == 0x283);
  CHECK(t2.dlc == 8);
  CHECK(std::vector<int>(t2.data, t2.data + 8) == std::vector<int>{0x04, 0x03, 0x02, 0x01, 0xD4, 0xFE, 0xFF, 0xFF});
  // Each parses back, and only from its own COB-ID range at its own length.
  CHECK(parse_rpdo1(r1)->mode == kModeCsp);
  CHECK(parse_rpdo2(r2)->target == -2);
  CHECK(parse_tpdo1(t1)->mode == -1);
  CHECK(parse_tpdo2(t2)->velocity == -300);
  CHECK(parse_tpdo2(t2)->position == 0x01020304);
  CHECK_FALSE(parse_tpdo1(t2).has_value());
  CHECK_FALSE(parse_rpdo1(r2).has_value());
  for (CanFrame f : {r1, r2, t1, t2}) {
    const auto parses = [](const CanFrame& g) {
      return parse_rpdo1(g).has_value() || parse_rpdo2(g).has_value() || parse_tpdo1(g).has_value() ||
             parse_tpdo2(g).has_value();
    };
    CHECK(parses(f));
    CanFrame longer = f;
    longer.dlc = static_cast<std::uint8_t>(f.dlc + 1);
    CanFrame shorter = f;
    shorter.dlc = static_cast<std::uint8_t>(f.dlc - 1);
    CanFrame rtr = f;
    rtr.rtr = true;
    CanFrame broadcast = f;
    broadcast.id &= 0x780;  // node 0
    for (const CanFrame& g : {longer, shorter, rtr, broadcast}) CHECK_FALSE(parses(g));
  }
}

TEST_CASE("cia402 master: a drive is set to cyclic synchronous position and walked to operation enabled") {
  Rig r;
  r.run_ms(100);
  CHECK(r.sdo_writes(kObjModeOfOperation).empty());  // the mode travels in RPDO1
  REQUIRE_FALSE(r.rpdo1s.empty());
  for (const CanFrame& f : r.rpdo1s) CHECK(parse_rpdo1(f)->mode == kModeCsp);
  CHECK(r.rpdo2s.size() == r.rpdo1s.size());  // both RPDOs each cycle
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().mode == kModeCsp);  // as the drive displays it
  CHECK(r.state == PowerState::operation_enabled);
  std::vector<std::uint16_t> cws;
  for (std::size_t k = 0; k < r.rpdo1s.size(); ++k)
    if (cws.empty() || cws.back() != r.cw_sent(k)) cws.push_back(r.cw_sent(k));
  CHECK(cws == std::vector<std::uint16_t>{kCwDisableVoltage, kCwShutdown, kCwSwitchOn, kCwEnableOperation});
  // Held where it was when enabled; then a set-point goes out in counts.
  CHECK(r.d().target == 1234);
  CHECK(parse_rpdo2(r.rpdo2s.back())->target == 1234);
  r.m.set_target(0, 1.5);
  r.run_ms(10);
  CHECK(parse_rpdo2(r.rpdo2s.back())->target == 1500);
  CHECK(r.position == 1500);
  CHECK(r.m.position(0) == Approx(1.5));
  CHECK(r.syncs >= 10);  // one SYNC per 10 ms cycle
  CHECK(r.syncs <= 11);
}

TEST_CASE("cia402 master: the velocity actual the drive reports is the drive's velocity in units per second") {
  Rig r;
  r.velocity = -2500;
  r.run_ms(30);
  CHECK(r.d().velocity == -2500);
  CHECK(r.m.velocity(0) == Approx(-2.5));
  r.velocity = 700;
  r.run_ms(10);
  CHECK(r.m.velocity(0) == Approx(0.7));
}

TEST_CASE("cia402 master: a drive heard only on TPDO1 waits and gets no RPDO until its TPDO2 comes") {
  Rig r;
  r.sends_tpdo2 = false;
  r.run_ms(100);
  CHECK(r.d().phase == Phase::waiting);
  CHECK(r.d().status_heard);
  CHECK_FALSE(r.d().pdo_heard());
  CHECK(r.rpdo1s.empty());
  CHECK(r.rpdo2s.empty());
  r.sends_tpdo2 = true;
  r.run_ms(100);
  CHECK(r.d().phase == Phase::enabled);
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
  for (std::size_t k = 0; k < stuck.rpdo1s.size(); ++k) {
    const std::uint16_t cw = stuck.cw_sent(k);
    if ((cw & kCwFaultReset) && !(prev & kCwFaultReset)) ++edges;
    prev = cw;
  }
  CHECK(edges == 3);
  CHECK(stuck.m.first_fault() == 0);
  CHECK(stuck.m.take_new_fault() == 0);
  CHECK(stuck.m.take_new_fault() == -1);  // reported once
}

TEST_CASE("cia402 master: a drive that does not show mode 8 is never enabled and fails with the mode it shows") {
  Rig r;
  r.takes_mode = false;
  r.mode = 1;  // profile position
  r.run_ms(200);
  CHECK(r.d().phase == Phase::failed);
  CHECK(r.d().error.code == Err::hardware);
  CHECK(std::string(r.d().error.text) ==
        "drive node 3 (joint3) shows mode 1 (profile position), not 8 (cyclic synchronous position), 100 ms after it "
        "was sent");
  CHECK(r.d().mode == 1);
  CHECK(r.state == PowerState::switch_on_disabled);  // never walked on
  for (std::size_t k = 0; k < r.rpdo1s.size(); ++k) CHECK(r.cw_sent(k) != kCwEnableOperation);
  CHECK(r.m.take_new_fault() == 0);
  // Once it takes the mode, enable walks it up.
  r.takes_mode = true;
  r.m.enable(r.now);
  r.run_ms(100);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().mode == kModeCsp);
}

TEST_CASE("cia402 master: a drive that leaves mode 8 while enabled is faulted with the mode it shows") {
  Rig r;
  r.run_ms(100);
  REQUIRE(r.d().phase == Phase::enabled);
  r.takes_mode = false;
  r.mode = 9;
  r.run_ms(10);
  CHECK(r.d().phase == Phase::faulted);
  CHECK(std::string(r.d().error.text) == "drive node 3 (joint3) left mode 8: shows mode 9 (cyclic synchronous velocity)");
  CHECK(r.m.take_new_fault() == 0);
  r.m.set_target(0, 9.0);
  r.run_ms(20);
  CHECK(r.cw_sent(r.rpdo1s.size() - 1) == kCwSwitchOn);  // disable operation
  CHECK(r.position != 9000);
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
  CHECK(r.cw_sent(r.rpdo1s.size() - 1) == kCwSwitchOn);
  CHECK(r.position != 9000);
}

TEST_CASE("cia402 master: PDO frames of the wrong length, RTR or a bad statusword are counted and change nothing") {
  Rig r;
  r.velocity = 40;
  r.run_ms(100);
  REQUIRE(r.d().phase == Phase::enabled);
  const auto before = r.d();
  CanFrame short_tpdo1 = tpdo1_frame(StatusPdo{3, 0x0218, 1});
  short_tpdo1.dlc = 2;
  CanFrame old_tpdo1 = tpdo1_frame(StatusPdo{3, 0x0218, 1});  // the 6-byte statusword + position frame
  old_tpdo1.dlc = 6;
  CanFrame short_tpdo2 = tpdo2_frame(ActualPdo{3, 777, 5});
  short_tpdo2.dlc = 6;
  CanFrame long_tpdo2 = tpdo2_frame(ActualPdo{3, 777, 5});
  long_tpdo2.dlc = 7;
  CanFrame rtr = tpdo2_frame(ActualPdo{3, 777, 5});
  rtr.rtr = true;
  CanFrame bad_sw = tpdo1_frame(StatusPdo{3, 0x0001, kModeCsp});  // no state has this statusword
  CanFrame short_emcy = emcy_frame(Emcy{3, kEmcyOverCurrent, 1});
  short_emcy.dlc = 2;
  for (const CanFrame& f : {short_tpdo1, old_tpdo1, short_tpdo2, long_tpdo2, rtr, bad_sw, short_emcy})
    (void)r.link.b().send(f);
  r.link.b().run(64, 0);
  r.link.a().run(0, 64);
  CHECK(r.m.bad_frames() == 7);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().position == before.position);
  CHECK(r.d().velocity == 40);
  CHECK(r.d().statusword == before.statusword);
  CHECK(r.d().mode == kModeCsp);
  CHECK(r.d().emcy_count == 0);
  // Well-formed PDOs from a node not driven here are counted apart.
  (void)r.link.b().send(tpdo1_frame(StatusPdo{9, 0x0237, kModeCsp}));
  (void)r.link.b().send(tpdo2_frame(ActualPdo{9, 5, 5}));
  r.link.b().run(64, 0);
  r.link.a().run(0, 64);
  CHECK(r.m.unknown_frames() == 2);
  CHECK(r.d().position == before.position);
}

TEST_CASE("cia402: TPDO3 and the expedited SDO upload and download frames carry their bytes and parse back") {
  const CanFrame t3 = tpdo3_frame(TorquePdo{3, -1234});
  CHECK(t3.id == 0x383);
  CHECK(t3.dlc == 2);
  CHECK(std::vector<int>(t3.data, t3.data + 2) == std::vector<int>{0x2E, 0xFB});
  CHECK(parse_tpdo3(t3)->torque == -1234);
  CHECK(parse_tpdo3(t3)->node == 3);
  CanFrame longer = t3;
  longer.dlc = 3;
  CanFrame rtr = t3;
  rtr.rtr = true;
  for (const CanFrame& g : {longer, rtr, tpdo2_frame(ActualPdo{3, 1, 2})}) CHECK_FALSE(parse_tpdo3(g).has_value());
  CHECK_FALSE(parse_tpdo2(t3).has_value());
  // Upload request: ccs 2, index little-endian, sub-index, no data.
  const CanFrame up = sdo_read_frame(SdoRead{3, kObjRatedTorque, 0});
  CHECK(up.id == 0x603);
  CHECK(up.dlc == 8);
  CHECK(std::vector<int>(up.data, up.data + 8) == std::vector<int>{0x40, 0x76, 0x60, 0, 0, 0, 0, 0});
  CHECK(parse_sdo_read(up)->index == kObjRatedTorque);
  CHECK_FALSE(parse_sdo_write(up).has_value());
  // Download of TPDO3's COB-ID (4 bytes: 0x23).
  const CanFrame down = sdo_write_frame(SdoWrite{3, kObjTpdo3Comm, 1, kPdoInvalid | 0x383, 4});
  CHECK(std::vector<int>(down.data, down.data + 8) == std::vector<int>{0x23, 0x02, 0x18, 1, 0x83, 0x03, 0, 0x80});
  CHECK_FALSE(parse_sdo_read(down).has_value());
  // Expedited upload replies with the size indicated: 4 bytes 0x43, 2 bytes 0x4B, 1 byte 0x4F.
  SdoReply r{3, kObjRatedTorque, 0, false, 0, true, 50000, 4};
  CanFrame f = sdo_reply_frame(r);
  CHECK(f.id == 0x583);
  CHECK(std::vector<int>(f.data, f.data + 8) == std::vector<int>{0x43, 0x76, 0x60, 0, 0x50, 0xC3, 0, 0});
  auto back = parse_sdo_reply(f);
  REQUIRE(back.has_value());
  CHECK(back->upload);
  CHECK(back->value == 50000);
  CHECK(back->size == 4);
  r.index = kObjTorqueActual;
  r.value = 0xFB2E;
  r.size = 2;
  f = sdo_reply_frame(r);
  CHECK(f.data[0] == 0x4B);
  f.data[6] = 0xAA;  // bytes past the size are not the value's
  back = parse_sdo_reply(f);
  REQUIRE(back.has_value());
  CHECK(back->value == 0xFB2E);
  CHECK(static_cast<std::int16_t>(back->value) == -1234);
  r.size = 1;
  r.value = 8;
  CHECK(sdo_reply_frame(r).data[0] == 0x4F);
  // A download's reply, an abort with its code.
  const auto done = parse_sdo_reply(sdo_reply_frame(SdoReply{3, kObjTpdo3Comm, 1, false, 0}));
  REQUIRE(done.has_value());
  CHECK_FALSE(done->upload);
  CHECK_FALSE(done->abort);
  CanFrame ab = sdo_reply_frame(SdoReply{3, kObjRatedTorque, 0, true, kAbortNoObject});
  CHECK(std::vector<int>(ab.data, ab.data + 8) == std::vector<int>{0x80, 0x76, 0x60, 0, 0x00, 0x00, 0x02, 0x06});
  CHECK(parse_sdo_reply(ab)->abort_code == kAbortNoObject);
  // What an expedited client cannot take: a segmented upload's first reply, an expedited one
  // without its size, a short frame.
  CanFrame seg = f;
  seg.data[0] = 0x41;
  CanFrame nosize = f;
  nosize.data[0] = 0x42;
  CanFrame shorter = ab;
  shorter.dlc = 4;
  for (const CanFrame& g : {seg, nosize, shorter}) CHECK_FALSE(parse_sdo_reply(g).has_value());
}

TEST_CASE("cia402 master: rated and max torque are read once by SDO and TPDO3 is made valid only while torque is wanted") {
  Rig r;
  r.torque = 123;
  r.run_ms(200);
  REQUIRE(r.d().phase == Phase::enabled);
  CHECK(r.sdo_reads(kObjRatedTorque) == 1);
  CHECK(r.sdo_reads(kObjMaxTorque) == 1);
  CHECK(r.d().rated_torque_mnm == 50000);
  CHECK(r.d().max_torque == 3000);
  double nm = -1;
  CHECK_FALSE(r.m.torque(0, nm));  // not wanted: TPDO3 stays off
  CHECK(r.sdo_writes(kObjTpdo3Comm).empty());
  CHECK(r.tpdo3s == 0);
  r.m.want_torque(true);
  r.run_ms(30);
  CHECK(r.sdo_writes(kObjTpdo3Comm) == std::vector<std::uint32_t>{0x383});
  CHECK(r.d().tpdo3_valid);
  REQUIRE(r.m.torque(0, nm));
  CHECK(nm == Approx(6.15));  // 123 per mille of 50 N m
  r.torque = -20;
  r.run_ms(10);
  REQUIRE(r.m.torque(0, nm));
  CHECK(nm == Approx(-1.0));
  CHECK(r.m.take_torque_error() == -1);
  // Not wanted any more: made invalid again, and the last reading goes stale in two cycles.
  r.m.want_torque(false);
  const int sent = r.tpdo3s;
  r.run_ms(40);
  CHECK(r.sdo_writes(kObjTpdo3Comm) == std::vector<std::uint32_t>{0x383, 0x80000383});
  CHECK_FALSE(r.d().tpdo3_valid);
  CHECK(r.tpdo3s <= sent + 1);
  CHECK_FALSE(r.m.torque(0, nm));
  CHECK(r.sdo_reads(kObjRatedTorque) == 1);  // read once
}

TEST_CASE("cia402 master: an SDO abort of the rated torque leaves the drive without torque, named once, still moving") {
  Rig r;
  r.abort_index = kObjRatedTorque;
  r.m.want_torque(true);
  r.run_ms(2000);
  CHECK(r.d().phase == Phase::enabled);  // it moves: only its torque is missing
  CHECK(r.d().torque_final);
  CHECK(r.d().torque_error.code == Err::hardware);
  CHECK(std::string(r.d().torque_error.text) ==
        "drive node 3 (joint3) SDO abort 0x06020000 (object does not exist) reading 0x6076 sub 0");
  CHECK(r.sdo_reads(kObjRatedTorque) == 1);  // an abort is not asked again
  CHECK(r.sdo_writes(kObjTpdo3Comm).empty());
  double nm = 0;
  CHECK_FALSE(r.m.torque(0, nm));
  CHECK(r.m.take_torque_error() == 0);
  CHECK(r.m.take_torque_error() == -1);  // named once
  CHECK(r.d().sdo_aborts == 1);
  // The same for the max torque, and a drive that refuses TPDO3 (abort on 0x1802).
  const std::pair<std::uint16_t, const char*> refused[] = {
      {kObjMaxTorque, "drive node 3 (joint3) SDO abort 0x06020000 (object does not exist) reading 0x6072 sub 0"},
      {kObjTpdo3Comm, "drive node 3 (joint3) SDO abort 0x06020000 (object does not exist) writing 0x1802 sub 1"}};
  for (const auto& [index, text] : refused) {
    Rig o;
    o.abort_index = index;
    o.m.want_torque(true);
    o.run_ms(500);
    CHECK(std::string(o.d().torque_error.text) == text);
    CHECK_FALSE(o.m.torque(0, nm));
  }
  // enable() after a fault sets its torque up afresh.
  (void)r.link.b().send(emcy_frame(Emcy{3, kEmcyOverCurrent, 0x21}));
  r.run_ms(20);
  REQUIRE(r.d().phase == Phase::faulted);
  r.abort_index = 0;
  r.m.enable(r.now);
  r.run_ms(300);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.sdo_reads(kObjRatedTorque) == 2);
  CHECK(r.m.torque(0, nm));
}

TEST_CASE("cia402 master: an SDO request left unanswered times out, is named, and is asked again after the retry time") {
  Rig r;
  r.answers_sdo = false;
  r.m.want_torque(true);
  r.run_ms(200);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.d().torque_error.code == Err::timeout);
  CHECK(std::string(r.d().torque_error.text) == "drive node 3 (joint3) no SDO reply in 50 ms reading 0x6076 sub 0");
  CHECK(r.m.take_torque_error() == 0);
  CHECK(r.sdo_reads(kObjRatedTorque) == 1);
  r.run_ms(1000);
  CHECK(r.sdo_reads(kObjRatedTorque) == 2);  // once more after a second
  CHECK(r.m.take_torque_error() == -1);      // the same trouble: named once
  double nm = 0;
  CHECK_FALSE(r.m.torque(0, nm));
  r.answers_sdo = true;
  r.torque = 10;
  r.run_ms(1100);
  CHECK(r.m.torque(0, nm));
  CHECK(nm == Approx(0.5));
  CHECK(r.d().sdo_timeouts == 2);
  // A reply nothing asked for is counted and changes nothing.
  const auto bad = r.m.bad_frames();
  (void)r.link.b().send(sdo_reply_frame(SdoReply{3, kObjRatedTorque, 0, false, 0, true, 1, 4}));
  r.run_ms(10);
  CHECK(r.m.bad_frames() == bad + 1);
  CHECK(r.d().rated_torque_mnm == 50000);
}

TEST_CASE("cia402 master: a torque actual beyond the drive's max torque is dropped and no torque is given until a good one") {
  Rig r;
  REQUIRE(r.streaming(40));
  double nm = 0;
  r.torque = 3001;  // max torque 3000 per mille
  r.run_ms(10);
  CHECK_FALSE(r.m.torque(0, nm));
  CHECK(r.d().torque_error.code == Err::out_of_range);
  CHECK(std::string(r.d().torque_error.text) ==
        "drive node 3 (joint3) torque actual 3001 per mille is beyond its max torque 3000: reading dropped");
  r.torque = -32768;
  r.run_ms(50);
  CHECK_FALSE(r.m.torque(0, nm));
  CHECK(r.d().torque_dropped >= 5);
  CHECK(r.m.take_torque_error() == 0);
  CHECK(r.m.take_torque_error() == -1);
  CHECK(r.d().torque == 40);  // the last good one kept, not given
  r.torque = -3000;
  r.run_ms(10);
  REQUIRE(r.m.torque(0, nm));
  CHECK(nm == Approx(-150.0));
  // A rated torque of 0 cannot scale anything.
  Rig z;
  z.rated = 0;
  z.m.want_torque(true);
  z.run_ms(200);
  CHECK(std::string(z.d().torque_error.text) == "drive node 3 (joint3) rated torque 0x6076 is 0 mN m");
  CHECK_FALSE(z.m.torque(0, nm));
}

TEST_CASE("cia402 master: a drive whose TPDO3 stops or that falls silent gives no torque, and it is named") {
  Rig r;
  REQUIRE(r.streaming(100));
  double nm = 0;
  r.sends_tpdo3 = false;
  r.run_ms(30);
  CHECK_FALSE(r.m.torque(0, nm));  // stale once two more SYNCs went unanswered
  r.run_ms(60);
  CHECK(std::string(r.d().torque_error.text) ==
        "drive node 3 (joint3) sends no torque actual (TPDO3) 5 SYNC cycles after it was made valid");
  CHECK(r.m.take_torque_error() == 0);
  r.sends_tpdo3 = true;
  r.run_ms(20);
  CHECK(r.m.torque(0, nm));
  // Silent: no frame at all, no heartbeat: no torque within two cycles, then the drive is
  // faulted by the heartbeat consumer.
  r.beating = false;
  r.sends_tpdo2 = false;
  r.sends_tpdo3 = false;
  r.run_ms(30);
  CHECK_FALSE(r.m.torque(0, nm));
  r.run_ms(400);
  CHECK(r.d().phase == Phase::faulted);
  CHECK_FALSE(r.m.torque(0, nm));
}

namespace {
// The DBC shipped for host tools (tools/can/magpie.dbc), whole.
std::string dbc_text() {
  const std::string path = std::string(MAGPIE_SOURCE_DIR) + "/tools/can/magpie.dbc";
  std::ifstream dbc(path);
  INFO(path);
  REQUIRE(dbc.good());
  std::stringstream ss;
  ss << dbc.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("cia402: the DBC shipped for host tools names the joint drives' TPDO3 with its torque actual") {
  const std::string text = dbc_text();
  for (int node = 1; node <= 6; ++node) {
    const CanFrame f = tpdo3_frame(TorquePdo{static_cast<std::uint8_t>(node), 0});
    const std::string name = "JOINT" + std::to_string(node);
    CHECK(text.find("BO_ " + std::to_string(f.id) + " " + name + "_TPDO3: " + std::to_string(f.dlc) + " " + name) !=
          std::string::npos);
  }
  CHECK(text.find(" SG_ TORQUE_ACTUAL : 0|16@1- (0.1,0)") != std::string::npos);
}

TEST_CASE("cia402 master: a client's max torque is written by a 2-byte SDO download and confirmed before it counts") {
  Cia402DriveDesc desc{3, "gripper", 1e6};
  desc.torque_required = true;
  Rig r(desc);
  r.max_writable = true;
  r.max_torque = 1000;
  r.rated = 40000;
  r.m.want_torque(0, true);
  r.run_ms(200);
  REQUIRE(r.d().phase == Phase::enabled);
  CHECK(r.d().max_torque == 1000);
  CHECK_FALSE(r.d().max_torque_set());  // nothing asked yet
  CHECK(r.sdo_writes(kObjMaxTorque).empty());
  r.m.set_max_torque(0, 750);  // 30 N of a 40 N drive
  CHECK_FALSE(r.d().max_torque_set());
  r.run_ms(30);
  CHECK(r.sdo_writes(kObjMaxTorque) == std::vector<std::uint32_t>{750});
  CHECK(r.max_torque == 750);
  CHECK(r.d().max_torque == 750);
  CHECK(r.d().max_torque_set());
  // Written once: the same value again sends nothing.
  r.m.set_max_torque(0, 750);
  r.run_ms(50);
  CHECK(r.sdo_writes(kObjMaxTorque).size() == 1);
  // Each download is two bytes (the object is a u16): command specifier 0x2B.
  for (const CanFrame& f : r.sdo_requests)
    if (auto w = parse_sdo_write(f); w && w->index == kObjMaxTorque) CHECK(f.data[0] == 0x2B);
  // The force actual under the new limit counts; the reading is in N (rated in mN).
  r.torque = 700;
  r.run_ms(20);
  double n = 0;
  REQUIRE(r.m.torque(0, n));
  CHECK(n == Approx(28.0));
  CHECK(r.d().phase == Phase::enabled);
}

TEST_CASE("cia402 master: a drive that needs its torque is faulted by an SDO abort and by a reading beyond its limit") {
  Cia402DriveDesc desc{3, "gripper", 1e6};
  desc.torque_required = true;
  Rig r(desc);  // each section starts from here: a 40 N gripper drive up with its force actual
  r.rated = 40000;
  r.max_torque = 1000;
  r.m.want_torque(0, true);
  r.run_ms(200);
  REQUIRE(r.d().phase == Phase::enabled);
  SECTION("an abort of the limit's download") {
    r.m.set_max_torque(0, 500);  // the rig refuses the download: object does not exist
    r.run_ms(30);
    CHECK(r.d().phase == Phase::faulted);
    CHECK(std::string(r.d().error.text) ==
          "drive node 3 (gripper) SDO abort 0x06020000 (object does not exist) writing 0x6072 sub 0");
    CHECK(r.m.take_new_fault() == 0);
    CHECK(r.m.take_new_fault() == -1);  // once
    CHECK(r.m.first_fault() == 0);
  }
  SECTION("a force actual beyond the limit") {
    r.torque = 1500;
    r.run_ms(20);
    CHECK(r.d().phase == Phase::faulted);
    CHECK(std::string(r.d().error.text) ==
          "drive node 3 (gripper) torque actual 1500 per mille is beyond its max torque 1000: reading dropped");
  }
  SECTION("a joint drive (torque optional) keeps moving after the same abort") {
    Rig joint;
    joint.m.want_torque(true);
    joint.run_ms(200);
    joint.m.set_max_torque(0, 500);
    joint.run_ms(30);
    CHECK(joint.d().phase == Phase::enabled);
    CHECK(joint.d().torque_final);
  }
}

TEST_CASE("cia402 master: a drive with torque off reads nothing by SDO and two clients share the cycle in order") {
  Cia402DriveDesc desc{3, "wheel_left", 10430.0};
  desc.torque = false;
  Rig r(desc);
  std::vector<int> calls;
  struct Ctx {
    std::vector<int>* calls;
    int id;
  } a{&calls, 1}, b{&calls, 2};
  auto client = [](void* ctx, std::uint64_t) {
    auto* c = static_cast<Ctx*>(ctx);
    c->calls->push_back(c->id);
  };
  REQUIRE(r.m.add_client(client, &a).ok());
  REQUIRE(r.m.add_client(client, &b).ok());
  REQUIRE(r.m.add_client(client, &b).ok());
  CHECK(r.m.add_client(client, &b).code() == Err::pool_exhausted);
  r.m.want_torque(true);
  r.run_ms(200);
  CHECK(r.d().phase == Phase::enabled);
  CHECK(r.sdo_requests.empty());
  double nm = 0;
  CHECK_FALSE(r.m.torque(0, nm));
  REQUIRE(calls.size() >= 30);
  for (std::size_t k = 0; k + 2 < calls.size(); k += 3) {
    CHECK(calls[k] == 1);
    CHECK(calls[k + 1] == 2);
  }
}

TEST_CASE("cia402: the DBC lists the base bus's gripper and wheel drives' PDOs at their COB-IDs and lengths") {
  const std::string text = dbc_text();
  const std::pair<int, std::string> drives[] = {{7, "GRIPPER"}, {8, "WHEEL_LEFT"}, {9, "WHEEL_RIGHT"}};
  for (const auto& [node, name] : drives) {
    const auto n = static_cast<std::uint8_t>(node);
    const std::pair<CanFrame, std::string> frames[] = {
        {rpdo1_frame(ControlPdo{n, 0, kModeCsp}), "_RPDO1: 3 ROBOT"},
        {rpdo2_frame(TargetPdo{n, 0}), "_RPDO2: 4 ROBOT"},
        {tpdo1_frame(StatusPdo{n, 0, kModeCsp}), "_TPDO1: 3 " + name},
        {tpdo2_frame(ActualPdo{n, 0, 0}), "_TPDO2: 8 " + name}};
    for (const auto& [f, tail] : frames) {
      INFO(name << tail);
      CHECK(text.find("BO_ " + std::to_string(f.id) + " " + name + tail) != std::string::npos);
    }
  }
  const CanFrame force = tpdo3_frame(TorquePdo{7, 0});
  CHECK(text.find("BO_ " + std::to_string(force.id) + " GRIPPER_TPDO3: 2 GRIPPER") != std::string::npos);
  CHECK(text.find("WHEEL_LEFT_TPDO3") == std::string::npos);  // the wheels send no torque actual
}
