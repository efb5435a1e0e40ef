// serial::Port over real pseudo-terminals (bytes, timeouts, hang-up, reopen at a link, line
// rates), and FTDI latency-timer detection on a fake sysfs.
#include "drivers/serial/port.h"

#include <gtest/gtest.h>
#include <pty.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <vector>

#include "tests/drivers/serial/line_rate_probe.h"

namespace armplan::serial {
namespace {

using namespace std::chrono_literals;

struct Pty {
  int master = -1, slave = -1;
  std::string name;
  Pty() {
    char buf[256];
    if (openpty(&master, &slave, buf, nullptr, nullptr) == 0) name = buf;
  }
  ~Pty() { Close(); }
  //! Both ends gone, as when an adapter is unplugged or an emulator exits.
  void Close() {
    if (master >= 0) ::close(master);
    if (slave >= 0) ::close(slave);
    master = slave = -1;
  }
};

bool Contains(const Status& s, const std::string& text) {
  return s.message().find(text) != std::string::npos;
}

std::string TempPath(const std::string& stem) {
  return (std::filesystem::temp_directory_path() / (stem + std::to_string(::getpid()))).string();
}

//! Reads from the port until want bytes came or a read timed out.
std::vector<uint8_t> ReadAll(Port& port, std::size_t want) {
  std::vector<uint8_t> in;
  uint8_t buf[3];
  while (in.size() < want) {
    StatusOr<std::size_t> n = port.Read(buf, 1s);
    EXPECT_TRUE(n.ok()) << n.status().ToString();
    if (!n.ok() || *n == 0) break;
    EXPECT_LE(*n, sizeof buf);  // never more than asked for
    in.insert(in.end(), buf, buf + *n);
  }
  return in;
}

TEST(SerialPort, RawBytesBothWaysAndTimeouts) {
  Pty pty;
  ASSERT_FALSE(pty.name.empty());
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok()) << port.status().ToString();
  EXPECT_TRUE((*port)->is_open());
  EXPECT_DOUBLE_EQ((*port)->ByteTimeSeconds(), 10e-6);

  // Bytes a cooked tty would mangle (CR, ^C, ^D, 0xFF) must pass untouched and not echo.
  const std::vector<uint8_t> out = {0xFF, 0xFF, 0x0D, 0x0A, 0x03, 0x04, 0x00, 0x7F};
  ASSERT_TRUE((*port)->Write(out).ok());
  std::vector<uint8_t> seen(out.size());
  ASSERT_EQ(::read(pty.master, seen.data(), seen.size()), static_cast<ssize_t>(out.size()));
  EXPECT_EQ(seen, out);
  ASSERT_EQ(::write(pty.master, out.data(), out.size()), static_cast<ssize_t>(out.size()));
  EXPECT_EQ(ReadAll(**port, out.size()), out);
  uint8_t buf[3];
  StatusOr<std::size_t> none = (*port)->Read(buf, 10ms);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(*none, 0u);  // nothing left: a timeout, not an error

  // A SCIP line goes out as it is: no LF -> CR LF mapping.
  ASSERT_TRUE((*port)->Write(AsBytes("VV\n"), 1s).ok());
  char line[8] = {};
  ASSERT_EQ(::read(pty.master, line, sizeof line), 3);
  EXPECT_STREQ(line, "VV\n");
}

TEST(SerialPort, DiscardInputDropsStaleBytes) {
  Pty pty;
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok());
  const uint8_t stale[] = {1, 2, 3};
  ASSERT_EQ(::write(pty.master, stale, 3), 3);
  ::usleep(20000);
  (*port)->DiscardInput();
  uint8_t buf[8];
  StatusOr<std::size_t> n = (*port)->Read(buf, 20ms);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0u);
  // Bytes after the discard are kept.
  ASSERT_EQ(::write(pty.master, stale, 3), 3);
  EXPECT_EQ(ReadAll(**port, 3), std::vector<uint8_t>(stale, stale + 3));
}

// The line rate the kernel holds after SetBaud, read back on the test's own descriptor: every
// Dynamixel rate is one of 2 Mbps / (v + 1), most of them not in the B* table.
TEST(SerialPort, AnyLineRateIsSetIncludingOneMegabit) {
  Pty pty;
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok()) << port.status().ToString();
  EXPECT_EQ(testing::LineRateBps(pty.slave), 1'000'000);
  for (int bps : {117'647, 57'142, 9'600, 2'000'000}) {  // AX baud codes 16, 34, 207; X series
    ASSERT_TRUE((*port)->SetBaud(bps).ok()) << bps;
    EXPECT_EQ((*port)->baud_bps(), bps);
    EXPECT_EQ(testing::LineRateBps(pty.slave), bps);
  }
  const Status zero = (*port)->SetBaud(0);
  EXPECT_EQ(zero.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(zero.message(), "expected a positive baud rate, got 0");
  EXPECT_EQ((*port)->baud_bps(), 2'000'000);
  EXPECT_EQ(Port::Open(pty.name, -1).status().code(), StatusCode::kInvalidArgument);
}

TEST(SerialPort, OtherEndClosingIsAnErrorNotAHang) {
  Pty pty;
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok());
  pty.Close();
  uint8_t buf[4];
  StatusOr<std::size_t> n = (*port)->Read(buf, 10s);
  ASSERT_FALSE(n.ok());
  EXPECT_EQ(n.status().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(n.status(), "read from " + pty.name)) << n.status().ToString();
  // The hang-up closed the port; every later call says why, including the first reason.
  EXPECT_FALSE((*port)->is_open());
  const Status w = (*port)->Write(std::vector<uint8_t>{1});
  EXPECT_EQ(w.code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(w, "serial port " + pty.name + " is closed since: " + n.status().message()))
      << w.ToString();
  EXPECT_EQ((*port)->Read(buf, 10ms).status().code(), StatusCode::kUnavailable);
  EXPECT_EQ((*port)->SetBaud(57'142).code(), StatusCode::kUnavailable);
}

TEST(SerialPort, WritingToAClosedPtyIsUnavailable) {
  Pty pty;
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok());
  pty.Close();
  const Status w = (*port)->Write(std::vector<uint8_t>{0xFF, 0xFF, 0x01}, 10s);
  EXPECT_EQ(w.code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(w, "write to " + pty.name)) << w.ToString();
  EXPECT_FALSE((*port)->is_open());
}

// A reader that takes nothing (a stalled adapter): the write gives up at its timeout and the
// port stays open, because the device is slow, not gone.
TEST(SerialPort, AStalledWriteTimesOutAndLeavesThePortOpen) {
  Pty pty;
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok());
  const std::vector<uint8_t> big(1 << 20, 0x55);  // more than a pty buffers
  const Status w = (*port)->Write(big, 50ms);
  EXPECT_EQ(w.code(), StatusCode::kDeadlineExceeded) << w.ToString();
  EXPECT_TRUE(Contains(w, "write to " + pty.name + ": expected 1048576 bytes taken within 50.0 ms"))
      << w.ToString();
  EXPECT_TRUE((*port)->is_open());
  uint8_t buf[4];
  StatusOr<std::size_t> n = (*port)->Read(buf, 1ms);
  ASSERT_TRUE(n.ok()) << n.status().ToString();
}

// An unplugged adapter that comes back under the same name (a udev symlink; here a link to a
// new pty): Reopen finds it and keeps the line rate. While it is away Reopen says why.
TEST(SerialPort, ReopenAtTheSamePathFindsTheNewDevice) {
  const std::string link = TempPath("armplan_serial_reopen_");
  std::filesystem::remove(link);
  auto first = std::make_unique<Pty>();
  std::filesystem::create_symlink(first->name, link);
  StatusOr<std::unique_ptr<Port>> port = Port::Open(link, 57'142);
  ASSERT_TRUE(port.ok()) << port.status().ToString();
  EXPECT_EQ((*port)->path(), link);

  first.reset();  // unplugged
  std::filesystem::remove(link);
  uint8_t buf[4];
  EXPECT_EQ((*port)->Read(buf, 10s).status().code(), StatusCode::kUnavailable);
  const Status absent = (*port)->Reopen();
  EXPECT_EQ(absent.code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(absent, "cannot open serial port " + link + ": No such file or directory"))
      << absent.ToString();
  EXPECT_FALSE((*port)->is_open());
  EXPECT_TRUE(Contains((*port)->Write(std::vector<uint8_t>{1}), "cannot open serial port " + link));

  Pty second;  // plugged back in
  std::filesystem::create_symlink(second.name, link);
  ASSERT_TRUE((*port)->Reopen().ok());
  EXPECT_TRUE((*port)->is_open());
  EXPECT_EQ((*port)->baud_bps(), 57'142);
  EXPECT_EQ(testing::LineRateBps(second.slave), 57'142);
  const std::vector<uint8_t> ping = {0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB};
  ASSERT_TRUE((*port)->Write(ping).ok());
  std::vector<uint8_t> seen(ping.size());
  ASSERT_EQ(::read(second.master, seen.data(), seen.size()), static_cast<ssize_t>(ping.size()));
  EXPECT_EQ(seen, ping);
  ASSERT_EQ(::write(second.master, ping.data(), ping.size()), static_cast<ssize_t>(ping.size()));
  EXPECT_EQ(ReadAll(**port, ping.size()), ping);
  std::filesystem::remove(link);
}

TEST(SerialPort, OpeningAMissingDeviceSaysWhich) {
  StatusOr<std::unique_ptr<Port>> port = Port::Open("/nonexistent/ttyUSB9", 1'000'000);
  ASSERT_FALSE(port.ok());
  EXPECT_EQ(port.status().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(port.status(), "cannot open serial port /nonexistent/ttyUSB9"))
      << port.status().ToString();
}

TEST(SerialPort, ADeviceThatIsNotATtyIsRefused) {
  StatusOr<std::unique_ptr<Port>> port = Port::Open("/dev/null", 1'000'000);
  ASSERT_FALSE(port.ok());
  EXPECT_EQ(port.status().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(port.status(), "/dev/null")) << port.status().ToString();
}

TEST(FtdiLatency, ReadsTheTimerFromSysfsAndAdvisesTheUdevRule) {
  const std::filesystem::path root = TempPath("armplan_sysfs_");
  std::filesystem::create_directories(root / "bus/usb-serial/devices/ttyUSB3");
  std::ofstream(root / "bus/usb-serial/devices/ttyUSB3/latency_timer") << "16\n";
  EXPECT_EQ(ReadFtdiLatencyTimerMs("/dev/ttyUSB3", root.string()), 16);
  EXPECT_EQ(ReadFtdiLatencyTimerMs("/dev/ttyUSB4", root.string()), std::nullopt);
  EXPECT_EQ(ReadFtdiLatencyTimerMs("/dev/ttyACM0", root.string()), std::nullopt);
  const std::string advice = FtdiLatencyAdvice("ttyUSB3", 16);
  EXPECT_NE(advice.find("16 ms"), std::string::npos);
  EXPECT_NE(advice.find("echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB3/latency_timer"),
            std::string::npos);
  EXPECT_NE(advice.find("ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVER==\"ftdi_sio\", "
                        "ATTR{latency_timer}=\"1\""),
            std::string::npos);
  std::filesystem::remove_all(root);
}

TEST(FtdiLatency, APtyIsNotAnFtdiAdapter) {
  Pty pty;
  StatusOr<std::unique_ptr<Port>> port = Port::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok());
  EXPECT_EQ((*port)->latency_timer_ms(), std::nullopt);
  EXPECT_EQ((*port)->LatencyWarning(), "");
}

}  // namespace
}  // namespace armplan::serial
