#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <vector>

#include "algo/core/arena.hpp"
#include "algo/core/result.hpp"
#include "algo/kinematics/forward.hpp"
#include "boards/emulator/board_desc.hpp"

using namespace magpie;

TEST_CASE("Result carries a value or a numbered error") {
  Result<int> good = 42;
  REQUIRE(good.ok());
  CHECK(*good == 42);
  Result<int> bad = Error::make(Err::out_of_range, "x=%d too big", 7);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code == Err::out_of_range);
  CHECK(std::string(bad.error().text) == "x=7 too big");
  CHECK(static_cast<int>(Err::pool_exhausted) == 7);
  CHECK(std::string(err_name(Err::line_too_long)) == "line_too_long");
}

TEST_CASE("Arena allocates aligned, reports exhaustion by name, rewinds") {
  std::vector<unsigned char> buf(1024);
  Arena a("planning", buf.data(), buf.size());
  auto p = a.allocate(10, 1);
  REQUIRE(p.ok());
  auto q = a.allocate(16, 64);
  REQUIRE(q.ok());
  CHECK(reinterpret_cast<std::uintptr_t>(*q) % 64 == 0);
  const auto mark = a.mark();
  auto r = a.alloc_array<double>(50);
  REQUIRE(r.ok());
  CHECK(r->size() == 50);
  CHECK((*r)[49] == 0.0);
  auto over = a.allocate(2000);
  REQUIRE_FALSE(over.ok());
  CHECK(over.error().code == Err::pool_exhausted);
  CHECK(std::strstr(over.error().text, "planning") != nullptr);
  // Memory handed out stays live until the arena is rewound below it or reset.
  const std::uint32_t epoch = a.resets();
  CHECK(a.live(r->data(), r->size_bytes(), epoch));
  CHECK(a.live(*q, 16, epoch));
  a.rewind(mark);
  CHECK(a.used() == mark);
  CHECK(a.high_water() >= mark + 400);
  CHECK_FALSE(a.live(r->data(), r->size_bytes(), epoch));
  CHECK(a.live(*q, 16, epoch));
  a.reset();
  CHECK(a.used() == 0);
  CHECK(a.resets() == epoch + 1);
  REQUIRE(a.allocate(200, 64).ok());  // the same bytes handed out again
  CHECK_FALSE(a.live(*q, 16, epoch));
  CHECK(a.live(*q, 16, a.resets()));
  CHECK_FALSE(a.live(buf.data() + 1000, 8, a.resets()));  // above the top
}

TEST_CASE("Pool hands out fixed slots and names itself when empty") {
  Pool<int, 3> pool("frames");
  auto a = pool.acquire();
  auto b = pool.acquire();
  auto c = pool.acquire();
  REQUIRE((a.ok() && b.ok() && c.ok()));
  auto d = pool.acquire();
  REQUIRE_FALSE(d.ok());
  CHECK(std::strstr(d.error().text, "frames") != nullptr);
  pool.release(*b);
  auto e = pool.acquire();
  REQUIRE(e.ok());
  CHECK(*e == *b);
  CHECK(pool.stats().high_water == 3 * sizeof(int));
}

TEST_CASE("xArm6 forward kinematics matches the known zero pose and the Jacobian matches finite differences") {
  const ArmModel& arm = emu::kEmulatorBoard.arm;
  const JointVector zero{};
  const Pose3 f = kin::flange_pose(arm, zero);
  // Reference from the URDF joint origins (xarm6.urdf.xacro), chained independently of the DH
  // table: flange at (0.207, 0, 0.112) m, its z axis pointing straight down.
  CHECK(f.translation().x() == Approx(0.207).margin(0.002));
  CHECK(f.translation().y() == Approx(0.0).margin(1e-9));
  CHECK(f.translation().z() == Approx(0.112).margin(0.002));
  CHECK(f.linear().col(2).z() == Approx(-1.0).margin(1e-6));
  const JointVector q{0.3, -0.4, -0.8, 0.2, 1.1, -0.5};
  const auto j = kin::jacobian(arm, q);
  const double h = 1e-6;
  for (int i = 0; i < kArmJoints; ++i) {
    JointVector qp = q;
    qp[i] += h;
    const Vec3 dp = (kin::flange_pose(arm, qp).translation() - kin::flange_pose(arm, q).translation()) / h;
    CHECK((dp - j.block<3, 1>(0, i)).norm() < 1e-4);
  }
  CHECK(kin::manipulability(arm, q) > 0.0);
}
