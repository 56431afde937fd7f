// The arm over the CAN drives: the firmware's CiA 402 master streams the joint-synchronous line
// as cyclic synchronous position set-points, the emulated joint drives follow them, and faults
// (a following error, a drive fault, a silent drive) stop the robot by name. Where the joints
// end is judged by the emulator's own arm, not by what the firmware reports.
#include <catch2/catch.hpp>

#include <cmath>
#include <optional>

#include "tests/firmware/fixture.hpp"

using namespace magpie;
using magpie::test::Booted;
using magpie::test::final_line;
using magpie::test::starts;
namespace co = magpie::hal::canopen;

namespace {

// The emulated arm's joint drives on their bus, the test playing the master at the other end.
struct DriveBench {
  hal::MemoryCanLink link;
  emu::EmuArm arm{emu::kEmulatorBoard.arm};
  emu::EmuCanDrives drives;
  std::vector<hal::CanFrame> got;  // what the drives sent
  std::uint64_t now = 0;
  DriveBench() {
    arm.reset(emu::kEmulatorBoard.arm_home);
    arm.set_servo_mode(true);
    REQUIRE(drives.attach(link.b(), emu::kEmulatorBoard.can_nodes, 0, &arm).ok());
    REQUIRE(link.a().subscribe(0, 0, [](void* ctx, const hal::CanFrame& f) { static_cast<std::vector<hal::CanFrame>*>(ctx)->push_back(f); }, &got).ok());
  }
  // One 5 ms step: `out` reaches the drives, they act, the motors move, their frames come back.
  void step(const std::vector<hal::CanFrame>& out) {
    for (const auto& f : out) REQUIRE(link.a().send(f).ok());
    link.a().run(64, 0);
    now += 5000;
    drives.step(now);
    arm.step(0.005);
    link.a().run(0, 64);
  }
};
}  // namespace

TEST_CASE("can arm: a console arm move goes over the drive bus and the emulated joints end where commanded") {
  Booted b(1, "test-tmp/can-arm-move", true);
  std::string why;
  REQUIRE(b.boot(why));
  b.send("wait 0.3");
  const std::string drives = b.send("drives");
  CHECK(starts(final_line(drives), "ok drives 6 enabled=6 faulted=0 cycle_ms=10"));
  CHECK(drives.find("drive 2 joint2 phase=enabled state=operation_enabled sw=0x1237 cw=0x000F mode=8") != std::string::npos);
  const auto* servo = b.board.can_drives().servo_of(4);
  REQUIRE(servo != nullptr);
  CHECK(servo->state == co::PowerState::operation_enabled);
  CHECK(servo->mode == co::kModeCsp);
  const std::uint32_t rpdos_before = servo->rpdos;

  const JointVector goal{0.4, -0.3, -1.2, 0.5, 1.2, -0.4};
  const JointVector start = b.board.emu_arm().state().q;
  CHECK(final_line(b.send("arm 0.4 -0.3 -1.2 0.5 1.2 -0.4")) == "ok arm target=0.4000,-0.3000,-1.2000,0.5000,1.2000,-0.4000");
  // Half-way through, the emulated joints stand on one line: the same fraction for each.
  for (int i = 0; i < 40; ++i) b.fw.tick();
  const JointVector mid = b.board.emu_arm().state().q;
  const double f0 = (mid[2] - start[2]) / (goal[2] - start[2]);
  CHECK(f0 > 0.05);
  CHECK(f0 < 0.95);
  for (int j = 0; j < kArmJoints; ++j)
    if (std::abs(goal[j] - start[j]) > 0.1) CHECK((mid[j] - start[j]) / (goal[j] - start[j]) == Approx(f0).margin(0.03));
  // The firmware's joint velocities are the drives' velocity actual: each joint moving the way
  // of its goal, all at the same fraction of their distance per second (one line).
  const hal::ArmState moving = b.fw.board().arm().state();
  const double rate = moving.qd[2] / (goal[2] - start[2]);
  CHECK(rate > 0.05);
  for (int j = 0; j < kArmJoints; ++j)
    if (std::abs(goal[j] - start[j]) > 0.1) CHECK(moving.qd[j] / (goal[j] - start[j]) == Approx(rate).epsilon(0.05));
  CHECK(final_line(b.send("wait arm 5")).rfind("ok", 0) == 0);
  const hal::ArmState truth = b.board.emu_arm().state();
  for (int j = 0; j < kArmJoints; ++j) CHECK(truth.q[j] == Approx(goal[j]).margin(2e-5));
  CHECK(servo->rpdos > rpdos_before + 60);  // RPDO1 and RPDO2 each 10 ms cycle through the move
  CHECK(final_line(b.send("status")).find("arm=still") != std::string::npos);
  // The firmware's report is the drives' position actual: within a count or two of the truth.
  const hal::ArmState seen = b.fw.board().arm().state();
  for (int j = 0; j < kArmJoints; ++j) CHECK(seen.q[j] == Approx(truth.q[j]).margin(2e-5));
  for (int j = 0; j < kArmJoints; ++j) CHECK(seen.qd[j] == truth.qd[j]);  // standing: 0 counts/s
  CHECK(final_line(b.send("drives")).find("faulted=0") != std::string::npos);
  CHECK(b.fw.board().drive_master(0)->bad_frames() == 0);
}

TEST_CASE("can arm: a frozen joint is a following error with EMCY 0x8611 and the robot stops until reset") {
  Booted b(1, "test-tmp/can-arm-following", true);
  std::string why;
  REQUIRE(b.boot(why));
  b.send("wait 0.3");
  CHECK(starts(final_line(b.send("fault inject joint_freeze 2")), "ok"));
  CHECK(starts(final_line(b.send("arm 0 -0.2 -0.9 0 1.5 0")), "ok arm"));
  const std::string during = b.send("wait 1");
  CHECK(during.find("# alarm drive node 2 (joint2) EMCY 0x8611 following error register 0x21") != std::string::npos);
  CHECK(during.find("# alarm estop (drive node 2 (joint2) EMCY 0x8611") != std::string::npos);
  CHECK(final_line(b.send("status")).find("state=estop") != std::string::npos);
  CHECK(b.board.can_drives().servo_of(2)->state == co::PowerState::fault);
  CHECK((b.board.can_drives().statusword_of(2) & co::kStatusFollowingError) != 0);
  CHECK(b.fw.board().arm().state().fault);
  // The other joints hold where they stood: nothing moves after the stop.
  const JointVector held = b.board.emu_arm().state().q;
  b.send("wait 0.5");
  for (int j = 0; j < kArmJoints; ++j) CHECK(b.board.emu_arm().state().q[j] == Approx(held[j]).margin(1e-9));
  const std::string d = b.send("drives");
  CHECK(d.find("drive 2 joint2 phase=faulted state=fault") != std::string::npos);
  CHECK(d.find("emcy=0x8611 emcys=1 faults=1 error=drive node 2 (joint2) EMCY 0x8611") != std::string::npos);
  CHECK(b.fw.board().arm().set_target(b.board.desc().arm_home).message() ==
        std::string("arm refused: drive node 2 (joint2) EMCY 0x8611 following error register 0x21"));

  CHECK(starts(final_line(b.send("fault clear")), "ok"));
  CHECK(starts(final_line(b.send("drives enable")), "ok drives enable"));
  b.send("wait 0.3");
  CHECK(starts(final_line(b.send("drives")), "ok drives 6 enabled=6 faulted=0"));
  CHECK(final_line(b.send("resume")) == "ok resume");
  CHECK(starts(final_line(b.send("arm home")), "ok arm"));
  CHECK(starts(final_line(b.send("wait arm 5")), "ok"));
  for (int j = 0; j < kArmJoints; ++j)
    CHECK(b.board.emu_arm().state().q[j] == Approx(b.board.desc().arm_home[j]).margin(2e-5));
}

TEST_CASE("can arm: a drive fault raises EMCY 0x2310 and a fault reset fails while it stays") {
  Booted b(1, "test-tmp/can-arm-drive-fault", true);
  std::string why;
  REQUIRE(b.boot(why));
  b.send("wait 0.3");
  CHECK(starts(final_line(b.send("fault inject drive_fault 5")), "ok fault injected drive_fault faults=drive_fault:5"));
  const std::string during = b.send("wait 0.1");
  CHECK(during.find("# alarm drive node 5 (joint5) EMCY 0x2310 register 0x21") != std::string::npos);
  CHECK(final_line(b.send("arm home")).rfind("error:6", 0) == 0);  // estopped
  CHECK(starts(final_line(b.send("drives enable")), "ok"));
  const std::string walk = b.send("wait 0.5");
  CHECK(walk.find("# alarm drive node 5 (joint5) still in fault after 3 fault resets (EMCY 0x2310)") != std::string::npos);
  CHECK(b.send("drives").find("drive 5 joint5 phase=failed state=fault") != std::string::npos);
  CHECK(final_line(b.send("fault inject drive_fault 8")).rfind("error:10", 0) == 0);  // a wheel: no CiA 402 drive
}

TEST_CASE("can arm: a silent joint drive faults the arm by name and a move is refused") {
  Booted b(1, "test-tmp/can-arm-silent", true);
  std::string why;
  REQUIRE(b.boot(why));
  b.send("wait 0.3");
  CHECK(starts(final_line(b.send("fault inject can_silent 3")), "ok"));
  const std::string during = b.send("wait 0.5");
  CHECK(during.find("# alarm CAN node 3 (joint3) silent: no heartbeat for 350 ms") != std::string::npos);
  CHECK(during.find("# alarm drive node 3 (joint3) silent: no heartbeat for 350 ms") != std::string::npos);
  CHECK(b.fw.board().arm().state().fault);
  CHECK(b.fw.board().arm().set_target(b.board.desc().arm_home).code() == Err::hardware);
  CHECK(final_line(b.send("status")).find("arm=fault") != std::string::npos);
}

TEST_CASE("emulated joint drive: SDO and RPDO1 take only CSP, the TPDOs carry mode, position and velocity, a jump is a following error") {
  DriveBench bench;
  auto& arm = bench.arm;
  auto& drives = bench.drives;
  auto& got = bench.got;
  auto step = [&](const std::vector<hal::CanFrame>& out) { bench.step(out); };
  step({});  // boot-up messages
  step({co::nmt_frame(co::NmtCommand::start, 0)});
  got.clear();
  step({co::sdo_write_frame({1, co::kObjModeOfOperation, 0, 1, 1}), co::sdo_write_frame({1, 0x6081, 0, 5, 4}),
        co::sdo_write_frame({1, co::kObjModeOfOperation, 0, 8, 1})});
  std::vector<co::SdoReply> replies;
  for (const auto& f : got)
    if (auto r = co::parse_sdo_reply(f)) replies.push_back(*r);
  REQUIRE(replies.size() == 3);
  CHECK(replies[0].abort);
  CHECK(replies[0].abort_code == co::kAbortValueRange);
  CHECK(replies[1].abort);
  CHECK(replies[1].abort_code == co::kAbortNoObject);
  CHECK_FALSE(replies[2].abort);
  CHECK(drives.servo_of(1)->mode == co::kModeCsp);
  // The last TPDO1 and TPDO2 node 1 sent in what came back.
  auto tpdos = [&](std::optional<co::StatusPdo>& t1, std::optional<co::ActualPdo>& t2) {
    t1.reset();
    t2.reset();
    for (const auto& f : got) {
      if (auto p = co::parse_tpdo1(f); p && p->node == 1) t1 = p;
      if (auto p = co::parse_tpdo2(f); p && p->node == 1) t2 = p;
    }
  };
  std::optional<co::StatusPdo> t1;
  std::optional<co::ActualPdo> t2;
  // Walk node 1 up; each SYNC answers with statusword + mode display and position + velocity.
  // A mode other than 8 in RPDO1 is not taken: the display stays and enable operation is refused.
  const double cpr = emu::kJointCountsPerRad;
  const auto here = static_cast<std::int32_t>(std::lround(arm.state().q[0] * cpr));
  step({co::nmt_frame(co::NmtCommand::reset_node, 1)});  // forget the SDO's mode
  step({co::nmt_frame(co::NmtCommand::start, 1)});
  REQUIRE(drives.servo_of(1)->mode == co::kModeNone);
  for (std::uint16_t cw : {co::kCwShutdown, co::kCwSwitchOn, co::kCwEnableOperation})
    step({co::rpdo1_frame({1, cw, 1}), co::rpdo2_frame({1, here}), co::sync_frame()});
  step({co::sync_frame()});
  tpdos(t1, t2);
  REQUIRE(t1.has_value());
  CHECK(t1->mode == co::kModeNone);
  CHECK(co::decode_statusword(t1->statusword) == co::PowerState::switched_on);
  for (std::uint16_t cw : {co::kCwShutdown, co::kCwSwitchOn, co::kCwEnableOperation})
    step({co::rpdo1_frame({1, cw, co::kModeCsp}), co::rpdo2_frame({1, here}), co::sync_frame()});
  CHECK(drives.servo_of(1)->state == co::PowerState::operation_enabled);
  got.clear();
  step({co::rpdo1_frame({1, co::kCwEnableOperation, co::kModeCsp}), co::rpdo2_frame({1, here + 1000}), co::sync_frame()});
  tpdos(t1, t2);
  REQUIRE(t1.has_value());
  REQUIRE(t2.has_value());
  CHECK(co::decode_statusword(t1->statusword) == co::PowerState::operation_enabled);
  CHECK(t1->mode == co::kModeCsp);
  CHECK(t2->position == here);  // sampled at SYNC
  CHECK(t2->velocity == 0);     // standing
  // 1000 counts: within one step; the next SYNC's velocity actual is the motor's mean velocity
  // over that cycle (one 5 ms step here).
  got.clear();
  step({co::sync_frame()});
  tpdos(t1, t2);
  REQUIRE(t2.has_value());
  CHECK(arm.state().q[0] == Approx((here + 1000) / cpr).margin(1e-6));
  CHECK(t2->position == std::lround(arm.state().q[0] * cpr));
  CHECK(t2->velocity == Approx(1000 / 0.005).margin(2));  // counts per second
  got.clear();
  step({co::sync_frame()});
  tpdos(t1, t2);
  REQUIRE(t2.has_value());
  CHECK(t2->velocity == 0);  // arrived: standing again
  // An RPDO2 of the wrong length (the 6-byte controlword + target frame) is dropped.
  hal::CanFrame old = co::rpdo2_frame({1, here});
  old.dlc = 6;
  step({old});
  step({});
  CHECK(arm.servo_target(0) == Approx((here + 1000) / cpr).margin(1e-12));
  // A jump of 0.5 rad: the motor cannot follow, the drive faults and says so.
  got.clear();
  step({co::rpdo1_frame({1, co::kCwEnableOperation, co::kModeCsp}),
        co::rpdo2_frame({1, here + static_cast<std::int32_t>(0.5 * cpr)}), co::sync_frame()});
  step({});
  step({});
  CHECK(drives.servo_of(1)->state == co::PowerState::fault);
  CHECK(drives.servo_of(1)->following_error);
  bool emcy = false;
  for (const auto& f : got)
    if (auto e = co::parse_emcy(f); e && e->node == 1) emcy = e->code == co::kEmcyFollowingError;
  CHECK(emcy);
  const double stopped = arm.state().q[0];
  step({co::rpdo1_frame({1, co::kCwEnableOperation, co::kModeCsp}), co::rpdo2_frame({1, here}), co::sync_frame()});
  CHECK(arm.state().q[0] == Approx(stopped).margin(1e-12));  // a faulted drive follows nothing
  // A short RPDO1 is dropped by the drive.
  hal::CanFrame bad = co::rpdo1_frame({1, co::kCwFaultReset, co::kModeCsp});
  bad.dlc = 2;
  step({bad});
  CHECK(drives.servo_of(1)->state == co::PowerState::fault);
}

TEST_CASE("emulated joint drive: rated and max torque by SDO, torque actual by SDO and in TPDO3 while valid, the arm's torque per mille of rated") {
  DriveBench bench;
  auto& arm = bench.arm;
  auto& drives = bench.drives;
  auto& got = bench.got;
  arm.set_torque(JointVector{1.234, -20.0, 5.5, 0.3, -0.77, 0.05});
  auto step = [&](const std::vector<hal::CanFrame>& out) {
    got.clear();
    bench.step(out);
  };
  auto replies = [&]() {
    std::vector<co::SdoReply> v;
    for (const auto& f : got)
      if (auto r = co::parse_sdo_reply(f)) v.push_back(*r);
    return v;
  };
  auto torque_pdos = [&](int node) {
    std::vector<std::int16_t> v;
    for (const auto& f : got)
      if (auto p = co::parse_tpdo3(f); p && p->node == node) v.push_back(p->torque);
    return v;
  };
  step({});
  step({co::nmt_frame(co::NmtCommand::start, 0)});
  // Node 2 (joint 2): rated 50 N m, max 300 %, torque actual the arm's joint torque (-20 N m and
  // the sensor's noise) in per mille of rated, rounded.
  const double tau2 = arm.state().tau[1];
  const auto expect2 = static_cast<std::int16_t>(std::lround(tau2 * 1e6 / emu::EmuCanDrives::kRatedTorqueMnm[1]));
  CHECK(expect2 == Approx(-400).margin(5));
  step({co::sdo_read_frame({2, co::kObjRatedTorque, 0}), co::sdo_read_frame({2, co::kObjMaxTorque, 0}),
        co::sdo_read_frame({2, co::kObjTorqueActual, 0}), co::sdo_read_frame({6, co::kObjRatedTorque, 0})});
  auto r = replies();
  REQUIRE(r.size() == 4);
  for (const auto& x : r) CHECK_FALSE(x.abort);
  CHECK(r[0].value == 50000);
  CHECK(r[0].size == 4);
  CHECK(r[1].value == 3000);
  CHECK(r[1].size == 2);
  CHECK(static_cast<std::int16_t>(r[2].value) == expect2);
  CHECK(r[2].size == 2);
  CHECK(drives.torque_actual(2) == expect2);
  CHECK(r[3].node == 6);
  CHECK(r[3].value == 8000);
  // TPDO3 is off at boot; made valid it comes on each SYNC, made invalid it stops.
  step({co::sync_frame()});
  CHECK(torque_pdos(2).empty());
  step({co::sdo_write_frame({2, co::kObjTpdo3Comm, 1, 0x382, 4})});
  CHECK(drives.servo_of(2)->tpdo3);
  REQUIRE(replies().size() == 1);
  CHECK_FALSE(replies()[0].abort);
  arm.set_torque(JointVector{0, 2.0, 0, 0, 0, 0});
  const auto expect_now = static_cast<std::int16_t>(std::lround(arm.state().tau[1] * 1e6 / 50000));
  step({co::sync_frame()});
  CHECK(torque_pdos(2) == std::vector<std::int16_t>{expect_now});
  CHECK(torque_pdos(1).empty());  // node 1's TPDO3 stays off
  // Its resolution is 1 per mille of rated: 0.05 N m here; the reading is within half of it.
  CHECK(std::abs(expect_now * 0.05 - arm.state().tau[1]) <= 0.025 + 1e-12);
  step({co::sdo_write_frame({2, co::kObjTpdo3Comm, 1, co::kPdoInvalid | 0x382, 4}), co::sync_frame()});
  CHECK(torque_pdos(2).empty());
  CHECK_FALSE(drives.servo_of(2)->tpdo3);
  // Refused: another COB-ID, a sub-index TPDO3 has not, writing what the drive measures, an
  // object it does not have.
  step({co::sdo_write_frame({2, co::kObjTpdo3Comm, 1, 0x390, 4}), co::sdo_write_frame({2, co::kObjTpdo3Comm, 2, 1, 1}),
        co::sdo_write_frame({2, co::kObjTorqueActual, 0, 5, 2}), co::sdo_read_frame({2, 0x6078, 0}),
        co::sdo_read_frame({2, co::kObjRatedTorque, 1})});
  r = replies();
  REQUIRE(r.size() == 5);
  CHECK(r[0].abort_code == co::kAbortValueRange);
  CHECK(r[1].abort_code == co::kAbortSubindex);
  CHECK(r[2].abort_code == co::kAbortReadOnly);
  CHECK(r[3].abort_code == co::kAbortNoObject);
  CHECK(r[4].abort_code == co::kAbortSubindex);
  for (const auto& x : r) CHECK(x.abort);
  CHECK_FALSE(drives.servo_of(2)->tpdo3);
  // A torque fault: the reading is beyond the drive's max torque.
  drives.set_torque_fault(2);
  CHECK(drives.torque_actual(2) == 32767);
  CHECK(drives.torque_actual(3) != 32767);
}
