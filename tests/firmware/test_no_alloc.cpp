// After freeze, the control-rate tasks make no heap allocation: count every operator new and
// malloc in this test binary across 10,000 ticks of a busy firmware.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <new>

#include "tests/firmware/fixture.hpp"

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);

namespace {
std::atomic<long> g_allocs{0};  // test instrumentation only
}

extern "C" void* malloc(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
extern "C" void free(void* p) { __libc_free(p); }
void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }

using magpie::test::Booted;

namespace {
enum class Drives { hal, can_arm, all_can };
void check_no_alloc_window(Drives mode) {
  const bool can_arm = mode != Drives::hal;
  Booted b(mode == Drives::all_can ? Booted::all_can(1, "test-tmp/storage") : Booted::options(1, "test-tmp/storage", can_arm));
  std::string why;
  REQUIRE(b.boot(why));
  // Warm up outside the counted window: first replies, first job start.
  b.send("telem on 20");
  b.send("wait 0.2");  // the CAN drives come up
  b.send("arm 0.5 -0.4 -0.7 0.1 1.2 0.3");
  b.send("gripper close 30");
  b.send("base 0.3 0.2 40");
  b.send("job checksum 1024");
  b.port.take_output();
  // Lines queued for the console to answer inside the counted window.
  b.port.push("status\ntasks\nmem\nversion\nbogus line\narm\ngripper\nbase\ncan\n");
  if (can_arm) b.port.push("drives\narm home\n");
  // Over CAN the gripper's new force limit is an SDO download inside the window.
  if (mode == Drives::all_can) b.port.push("gripper width 20 25\n");
  const long before = g_allocs.load();
  // The memory port's output buffer is reserved up front (1 MiB): it is read after the window.
  for (int i = 0; i < 10000; ++i) b.fw.tick();
  const long during = g_allocs.load() - before;
  CHECK(during == 0);
  CHECK(b.fw.scheduler().ticks() >= 10000);
  const std::string out = b.port.take_output();
  // The window really did work: replies to the queued lines, telemetry, the job finished.
  CHECK(out.find("ok status") != std::string::npos);
  CHECK(out.find("error:2 unknown command 'bogus'") != std::string::npos);
  CHECK(out.find("# telem ") != std::string::npos);
  CHECK_FALSE(b.fw.job_running());
  if (mode == Drives::can_arm) CHECK(out.find("ok drives 6 enabled=6 faulted=0") != std::string::npos);
  if (can_arm) CHECK(b.fw.board().drive_master(0)->sync_count() > 900);  // the CiA 402 cycle ran throughout
  if (mode == Drives::all_can) {
    CHECK(out.find("ok drives 9 enabled=9 faulted=0") != std::string::npos);
    CHECK(out.find("ok gripper target=20.0mm force=25.0N") != std::string::npos);
    CHECK(b.fw.board().drive_master(1)->sync_count() > 900);
    CHECK(b.board.can_drives(1).servo_of(7)->max_torque == 625);  // 25 N written in the window
    CHECK(b.fw.board().wheels().odometry().distance > 0.3);       // the base moved over its drives
  }
}
}  // namespace

TEST_CASE("no heap allocation in 10,000 ticks after freeze, with motion, telemetry, console and a job") {
  check_no_alloc_window(Drives::hal);
}

TEST_CASE("no heap allocation in 10,000 ticks with the arm over the CiA 402 drives") { check_no_alloc_window(Drives::can_arm); }

TEST_CASE("no heap allocation in 10,000 ticks with the arm, the gripper and the wheels over their CiA 402 drives") {
  check_no_alloc_window(Drives::all_can);
}
