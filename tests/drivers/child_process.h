// Test helpers for the tests that spawn a device binary (an emulator or the twin) and talk to it
// through the pty link it makes.
#pragma once

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <chrono>
#include <string>
#include <thread>

namespace armplan::testing {

//! Waits for a child to exit without hanging the test: SIGKILL after the timeout, then -1.
inline int WaitExit(pid_t pid, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

//! True once path exists (the binary made its link), false after the timeout.
inline bool WaitForLink(const std::string& path,
                        std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  struct stat st {};
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (::lstat(path.c_str(), &st) != 0) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace armplan::testing
