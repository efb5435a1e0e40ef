// armplan-twin standalone: both ptys serve the real drivers, a goal moves the simulated arm,
// ground truth and events arrive as JSON lines, and SIGTERM exits 0 and removes the links.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/hokuyo/urg_driver.h"
#include "planner/model/arm_config.h"
#include "tests/drivers/child_process.h"

extern char** environ;

namespace armplan::twin {
namespace {

using armplan::testing::WaitExit;
using armplan::testing::WaitForLink;

TEST(TwinBinary, ServesBothDevicesWritesTruthAndStopsCleanly) {
  char dir[] = "/tmp/armplan_twinbin_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string arm_link = std::string(dir) + "/arm", lidar_link = std::string(dir) + "/lidar",
                    truth = std::string(dir) + "/truth.jsonl";
  const std::string config = std::string(ARMPLAN_SOURCE_DIR) + "/config/crustcrawler_ax18a.yaml";
  const std::string scene = std::string(ARMPLAN_SOURCE_DIR) + "/config/scenes/default.yaml";
  std::string binary = ARMPLAN_TWIN_BINARY;
  std::vector<std::string> args = {
      binary,         "--config", config,    "--scene", scene,        "--servo-link", arm_link,
      "--lidar-link", lidar_link, "--truth", truth,     "--realtime", "--seed",       "5"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(::posix_spawn(&pid, binary.c_str(), nullptr, nullptr, argv.data(), environ), 0);
  ASSERT_TRUE(WaitForLink(arm_link) && WaitForLink(lidar_link)) << "no links after 10 s";

  StatusOr<ArmModel> model = LoadArmModel(config);
  ASSERT_TRUE(model.ok());
  {
    auto port = serial::Port::Open(arm_link, 1'000'000);
    ASSERT_TRUE(port.ok()) << port.status().ToString();
    dynamixel::Bus bus(std::move(*port), {.latency_allowance_s = 0.2});
    dynamixel::ArmServos arm(bus, *model);
    StatusOr<dynamixel::StartupReport> r = arm.Configure();
    ASSERT_TRUE(r.ok() && r->all_ok()) << (r.ok() ? r->ToString() : r.status().ToString());
    JointVector q = model->neutral_rad;
    q[0] = 0.5;
    ASSERT_TRUE(arm.SetMovingSpeed(0).ok());
    ASSERT_TRUE(arm.SetGoalJoints(q).ok());
    ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
    double yaw = 0;
    for (int i = 0; i < 300 && std::abs(yaw - 0.5) > 0.01; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      StatusOr<dynamixel::ArmFeedback> fb = arm.ReadFeedback();
      ASSERT_TRUE(fb.ok()) << fb.status().ToString();
      yaw = fb->joints_rad[0];
    }
    EXPECT_NEAR(yaw, 0.5, 0.01);
  }
  {
    hokuyo::DriverOptions opt;
    opt.port_path = lidar_link;
    hokuyo::UrgDriver lidar(opt);
    ASSERT_TRUE(lidar.Connect().ok());
    StatusOr<perception::LaserScan> scan = lidar.GrabScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    EXPECT_EQ(scan->ranges_m.size(), 1081u);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  const int status = WaitExit(pid, std::chrono::seconds(10));
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  struct stat st {};
  EXPECT_NE(::lstat(arm_link.c_str(), &st), 0) << "servo link left behind";
  EXPECT_NE(::lstat(lidar_link.c_str(), &st), 0) << "LIDAR link left behind";

  // Truth: state lines with both cylinders and the base yaw the driver commanded.
  std::ifstream in(truth);
  std::string line, last_state;
  int states = 0;
  while (std::getline(in, line)) {
    if (line.find("\"type\":\"state\"") != std::string::npos) {
      ++states;
      last_state = line;
    }
  }
  EXPECT_GT(states, 3);
  EXPECT_NE(last_state.find("\"name\":\"cylinder0\""), std::string::npos) << last_state;
  EXPECT_NE(last_state.find("\"name\":\"cylinder1\""), std::string::npos) << last_state;
  const std::size_t j = last_state.find("\"joints_rad\":[");
  ASSERT_NE(j, std::string::npos);
  EXPECT_NEAR(std::stod(last_state.substr(j + 14)), 0.5, 0.01) << last_state;
  ::unlink(truth.c_str());
  ::rmdir(dir);
}

TEST(TwinBinary, FastModeRunsItsDurationAndExitsByItself) {
  char dir[] = "/tmp/armplan_twinfast_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string d = dir;
  std::string binary = ARMPLAN_TWIN_BINARY;
  std::vector<std::string> args = {
      binary,
      "--config",
      std::string(ARMPLAN_SOURCE_DIR) + "/config/crustcrawler_ax18a.yaml",
      "--scene",
      std::string(ARMPLAN_SOURCE_DIR) + "/config/scenes/default.yaml",
      "--servo-link",
      d + "/arm",
      "--lidar-link",
      d + "/lidar",
      "--truth",
      d + "/truth.jsonl",
      "--fast",
      "--duration",
      "5",
      "--truth-period",
      "0.5"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t quiet;
  posix_spawn_file_actions_init(&quiet);
  posix_spawn_file_actions_addopen(&quiet, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  ASSERT_EQ(::posix_spawn(&pid, binary.c_str(), &quiet, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&quiet);
  // Generous bound only so a broken binary cannot hang the suite; speed is the benchmark's job.
  const int status = WaitExit(pid, std::chrono::seconds(120));
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::ifstream in(d + "/truth.jsonl");
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find("\"type\":\"state\"") != std::string::npos) last = line;
  }
  ASSERT_EQ(last.rfind("{\"t_s\":", 0), 0u) << last;
  // The last state line is within one truth period of the end.
  EXPECT_GE(std::stod(last.substr(7)), 4.5) << last;
  // Untouched, the arm keeps the neutral pose and the cylinders stand.
  EXPECT_EQ(last.find("\"tipped\":true"), std::string::npos) << last;
  ::unlink((d + "/truth.jsonl").c_str());
  ::rmdir(dir);
}

TEST(TwinBinary, RefusesAMissingArgumentAndABadConfig) {
  std::string binary = ARMPLAN_TWIN_BINARY;
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--config", "/nonexistent.yaml", "--scene", "/nonexistent.yaml",
                                 "--servo-link", "/tmp/x", "--lidar-link", "/tmp/y"},
        std::vector<std::string>{"--fast"}}) {
    std::vector<std::string> args = {binary};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t quiet;
    posix_spawn_file_actions_init(&quiet);
    posix_spawn_file_actions_addopen(&quiet, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    ASSERT_EQ(::posix_spawn(&pid, binary.c_str(), &quiet, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&quiet);
    const int status = WaitExit(pid, std::chrono::seconds(10));
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_NE(WEXITSTATUS(status), 0);
  }
}

}  // namespace
}  // namespace armplan::twin
