// The `dxl` tool and `armplan-dxl-emulator` as processes, over a real pty.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include "drivers/dynamixel/bus.h"
#include "drivers/dynamixel/emulator.h"
#include "tests/drivers/child_process.h"

extern char** environ;

namespace armplan::dynamixel {
namespace {

struct ToolRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

ToolRun Dxl(const std::string& port, const std::string& args) {
  // A wide latency allowance: on a loaded test machine a slow reply must not read as absent.
  const std::string cmd =
      std::string(DXL_BINARY) + " --port " + port + " --latency-ms 200 " + args + " 2>&1";
  ToolRun run;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) return run;
  char buf[512];
  while (std::fgets(buf, sizeof buf, pipe) != nullptr) run.output += buf;
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

class DxlTool : public ::testing::Test {
 protected:
  void SetUp() override {
    EmulatorOptions options;
    options.return_delay_code = 0;
    StatusOr<std::unique_ptr<Emulator>> emu = Emulator::Start(options);
    ASSERT_TRUE(emu.ok()) << emu.status().ToString();
    emulator_ = std::move(*emu);
    link_ = (std::filesystem::temp_directory_path() /
             ("armplan_dxl_tool_" + std::to_string(::getpid())))
                .string();
    ASSERT_TRUE(emulator_->Link(link_).ok());
  }
  std::unique_ptr<Emulator> emulator_;
  std::string link_;
};

bool Has(const ToolRun& r, const std::string& text) { return r.output.find(text) != std::string::npos; }

TEST_F(DxlTool, ScanPingReadWrite) {
  ToolRun scan = Dxl(link_, "scan 0 9");
  EXPECT_EQ(scan.exit_code, 0) << scan.output;
  EXPECT_TRUE(Has(scan, "ID   7 at 1000000 bps: AX-18A (model 18, firmware 41)")) << scan.output;
  EXPECT_TRUE(Has(scan, "7 servos found")) << scan.output;

  ToolRun ping = Dxl(link_, "ping 2");
  EXPECT_EQ(ping.exit_code, 0);
  EXPECT_TRUE(Has(ping, "servo 2 answers: AX-18A")) << ping.output;

  ToolRun write = Dxl(link_, "write 3 goal_position 700");
  EXPECT_EQ(write.exit_code, 0) << write.output;
  EXPECT_TRUE(Has(write, "goal_position <- 700 ticks (205.3 deg)")) << write.output;
  ToolRun read = Dxl(link_, "read 3 goal_position");
  EXPECT_TRUE(Has(read, "= 700 ticks (205.3 deg)")) << read.output;
  ToolRun delay = Dxl(link_, "read 3 return_delay_time");
  EXPECT_TRUE(Has(delay, "= 0 (0 us)")) << delay.output;

  ToolRun led = Dxl(link_, "led 4 on");
  EXPECT_EQ(led.exit_code, 0) << led.output;
  StatusOr<std::vector<uint8_t>> table = emulator_->ControlTable(4);
  ASSERT_TRUE(table.ok());
  EXPECT_EQ((*table)[25], 1);

  ToolRun monitor = Dxl(link_, "monitor 1 2 --count 2 --period-ms 1");
  EXPECT_EQ(monitor.exit_code, 0) << monitor.output;
  EXPECT_TRUE(Has(monitor, "512 ticks   150.1 deg")) << monitor.output;
}

TEST_F(DxlTool, ErrorsAreSpelledOut) {
  ToolRun range = Dxl(link_, "write 3 goal_position 2000");
  EXPECT_EQ(range.exit_code, 1);
  EXPECT_TRUE(Has(range, "goal_position: expected a value in [0, 1023], got 2000")) << range.output;
  ToolRun ro = Dxl(link_, "write 3 present_load 5");
  EXPECT_TRUE(Has(ro, "present_load (address 40) is read-only")) << ro.output;
  ToolRun missing = Dxl(link_, "ping 11");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(Has(missing, "PING to servo 11 failed after 3 attempts: no reply within")) << missing.output;
  ToolRun field = Dxl(link_, "read 3 goal");
  EXPECT_TRUE(Has(field, "unknown field 'goal'")) << field.output;
  ASSERT_TRUE(emulator_->CorruptReplyChecksums(2, 10).ok());
  ToolRun bad = Dxl(link_, "ping 2");
  EXPECT_TRUE(Has(bad, "bad checksum: expected 0x")) << bad.output;
  ASSERT_TRUE(emulator_->CorruptReplyChecksums(2, 0).ok());
  ASSERT_TRUE(emulator_->SetAlarm(5, 0x24).ok());
  ToolRun alarm = Dxl(link_, "read 5 present_temperature");
  EXPECT_TRUE(Has(alarm, "[servo reports: overload, overheating]")) << alarm.output;
}

TEST_F(DxlTool, SetIdChecksTheNewIdIsFreeAndVerifies) {
  ToolRun taken = Dxl(link_, "set-id 3 4");
  EXPECT_EQ(taken.exit_code, 1);
  EXPECT_TRUE(Has(taken, "ID 4 is already taken")) << taken.output;
  ToolRun absent = Dxl(link_, "set-id 12 13");
  EXPECT_EQ(absent.exit_code, 1);
  EXPECT_TRUE(Has(absent, "servo 12 does not answer")) << absent.output;
  ToolRun ok = Dxl(link_, "set-id 3 20");
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_TRUE(Has(ok, "servo 3 is now ID 20 (verified by ping)")) << ok.output;
  EXPECT_TRUE(emulator_->ControlTable(20).ok());
  EXPECT_FALSE(emulator_->ControlTable(3).ok());
}

TEST(DxlEmulatorBinary, ServesOnTheLinkUntilSigterm) {
  const std::string link = (std::filesystem::temp_directory_path() /
                            ("armplan_dxl_emu_" + std::to_string(::getpid())))
                               .string();
  const char* argv[] = {DXL_EMULATOR_BINARY, "--link", link.c_str(), "--ids", "1-3,9", nullptr};
  pid_t pid = 0;
  ASSERT_EQ(::posix_spawn(&pid, DXL_EMULATOR_BINARY, nullptr, nullptr, const_cast<char**>(argv), environ), 0);
  ASSERT_TRUE(testing::WaitForLink(link, std::chrono::seconds(5))) << "no link after 5 s";
  struct stat st;
  {
    StatusOr<std::unique_ptr<serial::Port>> port = serial::Port::Open(link, 1'000'000);
    ASSERT_TRUE(port.ok()) << port.status().ToString();
    BusOptions options;
    options.latency_allowance_s = 0.2;
    Bus bus(std::move(*port), options);
    // A scan pings each ID once, so on a loaded machine a descheduled emulator can miss one:
    // the scan must find nothing else, and each served ID must answer a ping (with retries).
    StatusOr<std::vector<int>> ids = bus.Scan(0, 10);
    ASSERT_TRUE(ids.ok()) << ids.status().ToString();
    for (int id : *ids) EXPECT_TRUE(id == 1 || id == 2 || id == 3 || id == 9) << "found " << id;
    for (int id : {1, 2, 3, 9}) EXPECT_TRUE(bus.Ping(id).ok()) << "servo " << id;
  }
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(::lstat(link.c_str(), &st), 0) << "link left behind";
}

}  // namespace
}  // namespace armplan::dynamixel
