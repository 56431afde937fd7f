// The console over a real pseudo-terminal, as a USB-serial client would use it.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include "hal/drivers/fd_serial.hpp"
#include "tests/firmware/fixture.hpp"

using namespace magpie;

namespace {
std::string read_some(int fd) {
  std::string s;
  char buf[1024];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0) break;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    s.append(buf, static_cast<std::size_t>(n));
  }
  return s;
}
}  // namespace

TEST_CASE("pty console: raw slave, banner, one reply per line, client may close and reconnect") {
  emu::EmulatorBoard board(emu::EmulatorOptions{1, false, "test-tmp/pty"});
  fw::Firmware fw(board);
  REQUIRE(fw.init().ok());
  hal::PtySerial pty;
  auto opened = hal::PtySerial::open_new(&pty);
  REQUIRE(opened.ok());
  CHECK(std::string(pty.slave_path()).rfind("/dev/pts/", 0) == 0);

  // The slave is raw from the start: no echo of what the client writes.
  int fd = ::open(pty.slave_path(), O_RDWR | O_NOCTTY);
  REQUIRE(fd >= 0);
  termios t;
  REQUIRE(tcgetattr(fd, &t) == 0);
  CHECK((t.c_lflag & ECHO) == 0);
  CHECK((t.c_lflag & ICANON) == 0);

  REQUIRE(fw.attach_console(pty).ok());
  fw.freeze();
  for (int i = 0; i < 3; ++i) fw.tick();
  CHECK(read_some(fd).rfind("# magpie ", 0) == 0);

  REQUIRE(::write(fd, "[5] version\r\nstatus\n", 20) == 20);
  std::string got;
  for (int i = 0; i < 10 && got.find("ok status") == std::string::npos; ++i) {
    fw.tick();
    got += read_some(fd);
  }
  CHECK(got.find("[5] ok magpie ") != std::string::npos);
  CHECK(got.find("\nok status t=") != std::string::npos);
  ::close(fd);

  // The client went away: the firmware keeps running and a new client is served.
  for (int i = 0; i < 5; ++i) fw.tick();
  fd = ::open(pty.slave_path(), O_RDWR | O_NOCTTY);
  REQUIRE(fd >= 0);
  std::string hello;
  for (int i = 0; i < 4; ++i) {
    fw.tick();
    hello += read_some(fd);
  }
  CHECK(hello.rfind("# magpie ", 0) == 0);  // each new client is greeted
  REQUIRE(::write(fd, "time\n", 5) == 5);
  got.clear();
  for (int i = 0; i < 10 && got.find("ok time") == std::string::npos; ++i) {
    fw.tick();
    got += read_some(fd);
  }
  CHECK(got.find("ok time t_us=") != std::string::npos);
  ::close(fd);
}
