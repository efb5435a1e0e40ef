// The standalone armplan-lidar-emulator: starts, links its pty, serves a driver, and on SIGTERM
// exits 0 and removes the link.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "drivers/hokuyo/urg_driver.h"
#include "tests/drivers/child_process.h"

extern char** environ;

namespace armplan::hokuyo {
namespace {

using armplan::testing::WaitExit;
using armplan::testing::WaitForLink;

TEST(EmulatorBinary, ServesUntilSigtermAndCleansUp) {
  char dir[] = "/tmp/armplan_emubin_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string link = std::string(dir) + "/lidar";
  const std::string scene = std::string(ARMPLAN_SOURCE_DIR) + "/config/scenes/default.yaml";
  std::string binary = ARMPLAN_EMULATOR_BINARY;
  std::vector<char*> argv = {binary.data(),
                             const_cast<char*>("--link"),
                             const_cast<char*>(link.c_str()),
                             const_cast<char*>("--scene"),
                             const_cast<char*>(scene.c_str()),
                             nullptr};
  pid_t pid = 0;
  ASSERT_EQ(::posix_spawn(&pid, binary.c_str(), nullptr, nullptr, argv.data(), environ), 0);
  ASSERT_TRUE(WaitForLink(link)) << "no link after 10 s";
  struct stat st {};
  ASSERT_EQ(::lstat(link.c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode));

  DriverOptions opt;
  opt.port_path = link;
  UrgDriver lidar(opt);
  const Status connected = lidar.Connect();
  EXPECT_TRUE(connected.ok()) << connected.ToString();
  StatusOr<perception::LaserScan> scan = lidar.GrabScan();
  EXPECT_TRUE(scan.ok()) << scan.status().ToString();
  if (scan.ok()) {
    EXPECT_EQ(scan->ranges_m.size(), 1081u);
  }
  lidar.Disconnect();

  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  const int status = WaitExit(pid, std::chrono::seconds(10));
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(::lstat(link.c_str(), &st), 0) << "link left behind";
  ::rmdir(dir);
}

TEST(EmulatorBinary, RefusesABadSceneFile) {
  std::string binary = ARMPLAN_EMULATOR_BINARY;
  std::vector<char*> argv = {binary.data(),
                             const_cast<char*>("--link"),
                             const_cast<char*>("/tmp/armplan_never"),
                             const_cast<char*>("--scene"),
                             const_cast<char*>("/nonexistent.yaml"),
                             nullptr};
  pid_t pid = 0;
  ASSERT_EQ(::posix_spawn(&pid, binary.c_str(), nullptr, nullptr, argv.data(), environ), 0);
  const int status = WaitExit(pid, std::chrono::seconds(10));
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
}

}  // namespace
}  // namespace armplan::hokuyo
