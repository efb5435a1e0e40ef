// termios2 read-back for port_test.cc; its own file, since <asm/termbits.h> clashes with <pty.h>.
#include "tests/drivers/serial/line_rate_probe.h"

#include <asm/ioctls.h>
#include <asm/termbits.h>

extern "C" int ioctl(int fd, unsigned long request, ...) noexcept;

namespace armplan::serial::testing {

std::optional<int> LineRateBps(int fd) {
  struct termios2 tio;
  if (ioctl(fd, TCGETS2, &tio) != 0) return std::nullopt;
  if ((tio.c_cflag & CBAUD) != BOTHER) return std::nullopt;
  return static_cast<int>(tio.c_ospeed);
}

}  // namespace armplan::serial::testing
