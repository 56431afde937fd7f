// The gripper and the wheels over their CiA 402 drives on the base's bus (the arm on its own):
// bring-up of all nine drives, a base move whose odometry is the wheel drives' position actual,
// the jaws' position and force limit, the squeeze at the commanded force against a blocked pad
// (force actual in TPDO3), the bumper, and the faults that stop the robot by name (EMCY, a
// silent node, an SDO abort, a force actual beyond the limit), malformed frames. Where the base
// and the jaws end is judged by the emulator's own devices, not by what the firmware reports.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "hal/drivers/can_base.hpp"
#include "tests/firmware/fixture.hpp"

using namespace magpie;
using magpie::test::Booted;
using magpie::test::final_line;
using magpie::test::starts;
namespace co = magpie::hal::canopen;

namespace {
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Every drive over CAN, booted, and (unless told not to) 0.3 s for the drives to come up.
struct AllCan {
  Booted b;
  explicit AllCan(const char* storage, bool wait_up = true) : b(Booted::all_can(1, storage)) {
    std::string why;
    REQUIRE(b.boot(why));
    if (wait_up) b.send("wait 0.3");
  }
};

// The base bus alone: the firmware's side (heartbeat consumer, master, CanGripper) against the
// emulated gripper drive, its jaws stopped by an object of a given width (each pad's stop).
struct GripBench {
  hal::MemoryCanLink link;
  emu::EmuGripper jaws{emu::kEmulatorBoard.gripper};
  emu::EmuCanDrives drives;
  co::HeartbeatMonitor hb;
  co::Cia402Master m;
  hal::CanGripper grip{emu::kEmulatorBoard.gripper};
  std::uint64_t now = 0;
  double stop = -1;  // each pad's stop from the centre [m] (< 0: nothing between the jaws)
  GripBench() {
    const hal::CanNodesDesc& nodes = emu::kEmulatorBoard.can_nodes;
    REQUIRE(drives.attach(link.b(), nodes, 1, nullptr, &jaws, nullptr).ok());
    REQUIRE(hb.attach(link.a(), nodes, 0, 1).ok());
    REQUIRE(hal::attach_base_drives(m, link.a(), nodes, 1, &grip, nullptr, 0).ok());
    REQUIRE(link.a().send(co::nmt_frame(co::NmtCommand::start, 0)).ok());
  }
  void tick() {
    hb.set_now(now);
    link.a().run(0, 64);
    while (auto i = hb.take_needs_start()) REQUIRE(link.a().send(co::nmt_frame(co::NmtCommand::start, hb.node(*i).desc.id)).ok());
    while (hb.check(now)) {
    }
    m.cycle(now, hb);
    link.a().run(64, 0);
    now += 5000;
    drives.step(now);
    jaws.step(0.005, stop, stop);
  }
  void run_s(double s) {
    for (int i = 0; i < static_cast<int>(s / 0.005); ++i) tick();
  }
};
}  // namespace

TEST_CASE("can base: all nine drives come up on two buses and a base move's odometry is the wheel drives' position actual") {
  AllCan up("test-tmp/can-base-move");
  Booted& b = up.b;
  const std::string drives = b.send("drives");
  INFO(drives);
  CHECK(starts(final_line(drives), "ok drives 9 enabled=9 faulted=0 cycle_ms=10"));
  CHECK(has(drives, "drive 7 gripper phase=enabled state=operation_enabled"));
  CHECK(has(drives, "drive 8 wheel_left phase=enabled state=operation_enabled"));
  CHECK(has(drives, "drive 9 wheel_right phase=enabled state=operation_enabled"));
  const std::string can = b.send("can");
  CHECK(has(can, "bus drives tx="));
  CHECK(has(can, "bus base_drives tx="));
  CHECK(final_line(can) == "ok can nodes=9 silent=0 console=none");
  // Each bus has its own SYNC producer: the arm's master and the base's.
  REQUIRE(b.fw.board().drive_master(0) != nullptr);
  REQUIRE(b.fw.board().drive_master(1) != nullptr);
  CHECK(b.fw.board().drive_master(1)->count() == 3);
  CHECK(b.board.can_drives(1).servo_of(8)->syncs > 20);

  const Pose2 start = b.board.emu_wheels().true_pose();
  CHECK(starts(final_line(b.send("base 0.2 0.3 2")), "ok"));
  b.send("wait 1");
  // Moving: the firmware's speed is the drives' velocity actual, near the command.
  const hal::Odometry moving = b.fw.board().wheels().odometry();
  CHECK(moving.v == Approx(0.2).margin(0.01));
  CHECK(moving.w == Approx(0.3).margin(0.02));
  b.send("wait 2");
  const Pose2 truth = b.board.emu_wheels().true_pose();
  const hal::Odometry seen = b.fw.board().wheels().odometry();
  const hal::Odometry encoders = b.board.emu_wheels().odometry();  // the emulator's own integration
  const double travelled = std::hypot(truth.x - start.x, truth.y - start.y);
  INFO("true " << truth.x << "," << truth.y << "," << truth.yaw << " seen " << seen.pose.x << "," << seen.pose.y << ","
               << seen.pose.yaw << " travelled " << travelled);
  CHECK(travelled > 0.35);
  CHECK(truth.yaw - start.yaw == Approx(0.6).margin(0.05));  // 0.3 rad/s for 2 s, with the ramps
  // The drives' counts integrate to the emulator's own encoder odometry within a few counts.
  CHECK(std::hypot(seen.pose.x - encoders.pose.x, seen.pose.y - encoders.pose.y) < 1e-4);
  CHECK(seen.pose.yaw == Approx(encoders.pose.yaw).margin(1e-3));
  CHECK(std::hypot(seen.pose.x - truth.x, seen.pose.y - truth.y) < 0.02 * travelled);
  CHECK(seen.distance == Approx(encoders.distance).margin(1e-3));
  CHECK(std::abs(seen.v) < 1e-3);  // stopped after the command's 2 s
  CHECK(final_line(b.send("drives")).find("faulted=0") != std::string::npos);
  CHECK(b.fw.board().drive_master(1)->bad_frames() == 0);
}

TEST_CASE("can base: the jaws close and open over their drive, the command's force written as its max torque") {
  AllCan up("test-tmp/can-base-grip");
  Booted& b = up.b;
  CHECK(starts(final_line(b.send("gripper width 40 30")), "ok gripper target=40.0mm force=30.0N"));
  CHECK(starts(final_line(b.send("wait gripper 3")), "ok"));
  const auto* servo = b.board.can_drives(1).servo_of(7);
  REQUIRE(servo != nullptr);
  CHECK(servo->max_torque == 750);  // 30 N of the drive's rated 40 N
  CHECK(b.board.emu_gripper().commanded_force() == Approx(30.0));
  CHECK(b.board.emu_gripper().state().width == Approx(0.040).margin(2e-5));
  CHECK(b.fw.board().gripper().state().width == Approx(b.board.emu_gripper().state().width).margin(2e-6));
  CHECK_FALSE(b.fw.board().gripper().state().moving);
  CHECK(starts(final_line(b.send("gripper open")), "ok"));
  // Moving at the gripper's speed (50 mm/s): half-way after about 0.45 s.
  b.send("wait 0.3");
  CHECK(b.fw.board().gripper().state().moving);
  const double mid = b.board.emu_gripper().state().width;
  CHECK(mid > 0.045);
  CHECK(mid < 0.070);
  CHECK(starts(final_line(b.send("wait gripper 3")), "ok"));
  CHECK(b.board.emu_gripper().state().width == Approx(0.085).margin(2e-5));
  CHECK(servo->max_torque == 0);  // opening: no squeeze
  CHECK(final_line(b.send("drives")).find("faulted=0") != std::string::npos);
}

TEST_CASE("can gripper: the squeeze on a blocked pad is the commanded force, read back as force actual, never let go on a change") {
  GripBench g;
  g.run_s(0.3);
  REQUIRE(g.m.drive(0).phase == co::Cia402Master::Phase::enabled);
  g.stop = 0.020;  // a 40 mm object between the pads
  REQUIRE(g.grip.command(0, 40).ok());
  g.run_s(1.5);
  hal::GripperState s = g.grip.state();
  CHECK(s.contact[0]);
  CHECK(s.contact[1]);
  CHECK_FALSE(s.moving);
  CHECK(s.width == Approx(0.040).margin(1e-6));
  CHECK(s.force[0] == Approx(40.0).margin(0.04));
  CHECK(g.jaws.state().force[0] == Approx(40.0));
  // Relaxed to 31.7 N: the jaws squeeze throughout (the line waits for the new limit, holding).
  REQUIRE(g.grip.command(0, 31.7).ok());
  double least = 1e9;
  for (int i = 0; i < 100; ++i) {
    g.tick();
    least = std::min(least, g.jaws.state().force[0]);
  }
  CHECK(least > 30.0);
  s = g.grip.state();
  CHECK(s.force[0] == Approx(31.72).margin(0.021));  // 793 per mille of 40 N
  CHECK(g.drives.servo_of(7)->max_torque == 793);
  CHECK(g.m.drive(0).torque_readings > 100);
  CHECK(g.m.bad_frames() == 0);
  // Opened: the jaws leave the object, no force.
  REQUIRE(g.grip.command(0.085, 0).ok());
  g.run_s(1.5);
  s = g.grip.state();
  CHECK_FALSE(s.contact[0]);
  CHECK(s.width == Approx(0.085).margin(2e-5));
  CHECK(s.force[0] == 0.0);
  CHECK(g.m.first_fault() == -1);
}

TEST_CASE("can base: a gripper drive fault stops the robot by name and the jaws keep their grip") {
  AllCan up("test-tmp/can-base-grip-fault");
  Booted& b = up.b;
  b.send("gripper width 30 35");
  b.send("wait gripper 3");
  CHECK(starts(final_line(b.send("fault inject drive_fault 7")), "ok fault injected drive_fault faults=drive_fault:7"));
  const std::string during = b.send("wait 0.1");
  CHECK(has(during, "# alarm drive node 7 (gripper) EMCY 0x2310 register 0x21"));
  CHECK(final_line(b.send("status")).find("state=estop") != std::string::npos);
  CHECK(b.fw.board().gripper().state().fault);
  CHECK(b.fw.board().gripper().command(0.085, 0).code() == Err::hardware);
  CHECK(b.board.emu_gripper().commanded_force() == Approx(35.0));  // the grip is kept
  b.send("wait 0.5");
  CHECK(b.board.emu_gripper().state().width == Approx(0.030).margin(2e-5));
  CHECK(starts(final_line(b.send("fault clear")), "ok"));
  CHECK(starts(final_line(b.send("drives enable")), "ok"));
  b.send("wait 0.3");
  CHECK(starts(final_line(b.send("drives")), "ok drives 9 enabled=9 faulted=0"));
  CHECK(final_line(b.send("resume")) == "ok resume");
  CHECK(starts(final_line(b.send("gripper open")), "ok"));
  CHECK(starts(final_line(b.send("wait gripper 3")), "ok"));
  CHECK(b.board.emu_gripper().state().width == Approx(0.085).margin(2e-5));
}

TEST_CASE("can base: an SDO abort of the gripper's force limit and a force actual beyond it stop the robot by name") {
  SECTION("SDO abort") {
    AllCan up("test-tmp/can-base-sdo-abort");
    Booted& b = up.b;
    CHECK(starts(final_line(b.send("fault inject sdo_abort 7")), "ok fault injected sdo_abort faults=sdo_abort:7"));
    CHECK(starts(final_line(b.send("gripper close 25")), "ok"));
    const std::string during = b.send("wait 0.2");
    INFO(during);
    CHECK(has(during, "# alarm drive node 7 (gripper) SDO abort 0x08000022 (not possible in the present device state) "
                      "writing 0x6072 sub 0"));
    CHECK(final_line(b.send("status")).find("state=estop") != std::string::npos);
    // The jaws never closed under a limit they were not given.
    CHECK(b.board.emu_gripper().state().width == Approx(0.085).margin(1e-3));
    CHECK(has(b.send("drives"), "drive 7 torque_error=drive node 7 (gripper) SDO abort 0x08000022"));
  }
  SECTION("force actual beyond the limit") {
    AllCan up("test-tmp/can-base-force-fault");
    Booted& b = up.b;
    CHECK(starts(final_line(b.send("fault inject torque_fault 7")), "ok"));
    const std::string during = b.send("wait 0.1");
    INFO(during);
    CHECK(has(during, "# alarm drive node 7 (gripper) torque actual 32767 per mille is beyond its max torque"));
    CHECK(final_line(b.send("status")).find("state=estop") != std::string::npos);
  }
  SECTION("an SDO abort on a joint drive is no stop: the arm only loses its torque") {
    AllCan up("test-tmp/can-base-joint-abort", false);
    Booted& b = up.b;
    CHECK(starts(final_line(b.send("fault inject sdo_abort 2")), "ok"));
    const std::string during = b.send("wait 0.5");
    CHECK(has(during, "# event drive node 2 (joint2) SDO abort 0x08000022"));
    CHECK(has(during, "(no joint torque)"));
    CHECK(final_line(b.send("status")).find("state=ready") != std::string::npos);
  }
}

TEST_CASE("can base: a silent wheel drive and a wheel drive fault stop the base by name and it stays stopped") {
  SECTION("silent") {
    AllCan up("test-tmp/can-base-wheel-silent");
    Booted& b = up.b;
    CHECK(starts(final_line(b.send("fault inject can_silent 8")), "ok"));
    const std::string during = b.send("wait 0.5");
    CHECK(has(during, "# alarm CAN node 8 (wheel_left) silent: no heartbeat for 350 ms"));
    CHECK(has(during, "# alarm drive node 8 (wheel_left) silent: no heartbeat for 350 ms"));
    CHECK(final_line(b.send("resume")) == "error:11 CAN node 8 (wheel_left) silent: resume refused");
    const Status refused = b.fw.board().wheels().set_velocity(0.1, 0);
    CHECK(refused.code() == Err::hardware);
    CHECK(std::string(refused.message()) == "base refused: drive node 8 (wheel_left) silent: no heartbeat for 350 ms");
  }
  SECTION("drive fault while moving") {
    AllCan up("test-tmp/can-base-wheel-fault");
    Booted& b = up.b;
    CHECK(starts(final_line(b.send("base 0.3 0 3")), "ok"));
    b.send("wait 1");
    CHECK(starts(final_line(b.send("fault inject drive_fault 9")), "ok"));
    const std::string during = b.send("wait 0.5");
    CHECK(has(during, "# alarm drive node 9 (wheel_right) EMCY 0x2310 register 0x21"));
    CHECK(final_line(b.send("status")).find("state=estop") != std::string::npos);
    b.send("wait 1");  // the base brakes within its acceleration (0.3 m/s: 0.6 s)
    const Pose2 held = b.board.emu_wheels().true_pose();
    b.send("wait 1");
    const Pose2 after = b.board.emu_wheels().true_pose();
    CHECK(std::hypot(after.x - held.x, after.y - held.y) < 1e-3);  // stopped, no runaway
    CHECK(b.fw.board().wheels().set_velocity(0.1, 0).code() == Err::hardware);
  }
}

TEST_CASE("can base: the bumper in the wheel drives' statusword stops the base at the desk without a following error") {
  AllCan up("test-tmp/can-base-bumper");
  Booted& b = up.b;
  CHECK(starts(final_line(b.send("base 0.4 0 6")), "ok"));
  const std::string out = b.send("wait 6.5");
  CHECK(has(out, "# event bumper at"));
  CHECK(final_line(b.send("base")).find("bumper=1") != std::string::npos);
  // Ahead: the desk (near edge 0.9 m, footprint radius 0.3 m), judged by the emulator's base.
  CHECK(b.board.emu_wheels().true_pose().x <= 0.6 + 1e-9);
  CHECK(b.board.emu_wheels().true_pose().x > 0.55);
  CHECK(starts(final_line(b.send("drives")), "ok drives 9 enabled=9 faulted=0"));
  CHECK(final_line(b.send("status")).find("state=ready") != std::string::npos);
  // Backing off works: a new command leaves the desk.
  CHECK(starts(final_line(b.send("base -0.2 0 1")), "ok"));
  b.send("wait 1.5");
  CHECK(b.board.emu_wheels().true_pose().x < 0.45);
  CHECK(final_line(b.send("base")).find("bumper=0") != std::string::npos);
}

TEST_CASE("can base: malformed PDO and EMCY frames on the base bus are counted and change nothing") {
  AllCan up("test-tmp/can-base-bad-frames");
  Booted& b = up.b;
  const auto* m = b.fw.board().drive_master(1);
  REQUIRE(m != nullptr);
  const std::uint32_t bad = m->bad_frames();
  const hal::GripperState grip = b.fw.board().gripper().state();
  const Pose2 pose = b.fw.board().wheels().odometry().pose;
  hal::MemoryCanEnd& bus = b.board.drives_end(1);
  hal::CanFrame short_tpdo1{co::kTpdo1Base + 7, 2, {0x37, 0x12}};
  hal::CanFrame rtr_tpdo2{co::kTpdo2Base + 8, 8, {}};
  rtr_tpdo2.rtr = true;
  hal::CanFrame no_state{co::kTpdo1Base + 9, 3, {0x01, 0x00, 8}};  // a statusword no state matches
  hal::CanFrame short_emcy{co::kEmcyBase + 7, 3, {0x10, 0x23, 0x21}};
  hal::CanFrame long_tpdo3{co::kTpdo3Base + 7, 5, {0xFF, 0x7F, 0, 0, 0}};
  for (const auto& f : {short_tpdo1, rtr_tpdo2, no_state, short_emcy, long_tpdo3}) REQUIRE(bus.send(f).ok());
  b.send("wait 0.1");
  CHECK(m->bad_frames() == bad + 5);
  CHECK(starts(final_line(b.send("drives")), "ok drives 9 enabled=9 faulted=0"));
  CHECK(final_line(b.send("status")).find("state=ready") != std::string::npos);
  CHECK(b.fw.board().gripper().state().width == Approx(grip.width).margin(1e-6));
  CHECK(b.fw.board().wheels().odometry().pose.x == Approx(pose.x).margin(1e-6));
}
