// The line rate the kernel holds for a tty, read with termios2 on the test's own descriptor: an
// independent check of what serial::Port::SetBaud set.
#pragma once

#include <optional>

namespace armplan::serial::testing {

//! The output rate of fd's tty [bit/s] if it is set with BOTHER (any rate); nullopt otherwise.
std::optional<int> LineRateBps(int fd);

}  // namespace armplan::serial::testing
