// SerialPort over a real pseudo-terminal, and FTDI latency-timer detection on a fake sysfs.
#include "drivers/dynamixel/serial_port.h"

#include <gtest/gtest.h>
#include <pty.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace armplan::dynamixel {
namespace {

struct Pty {
  int master = -1, slave = -1;
  std::string name;
  Pty() {
    char buf[256];
    if (openpty(&master, &slave, buf, nullptr, nullptr) == 0) name = buf;
  }
  ~Pty() {
    if (master >= 0) ::close(master);
    if (slave >= 0) ::close(slave);
  }
};

TEST(SerialPort, RawBytesBothWaysAndTimeouts) {
  Pty pty;
  ASSERT_FALSE(pty.name.empty());
  StatusOr<std::unique_ptr<SerialPort>> port = SerialPort::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok()) << port.status().ToString();
  EXPECT_DOUBLE_EQ((*port)->ByteTimeSeconds(), 10e-6);

  // Bytes a cooked tty would mangle (CR, ^C, ^D, 0xFF) must pass untouched and not echo.
  const std::vector<uint8_t> out = {0xFF, 0xFF, 0x0D, 0x0A, 0x03, 0x04, 0x00, 0x7F};
  ASSERT_TRUE((*port)->Write(out).ok());
  std::vector<uint8_t> seen(out.size());
  ASSERT_EQ(::read(pty.master, seen.data(), seen.size()), static_cast<ssize_t>(out.size()));
  EXPECT_EQ(seen, out);
  ASSERT_EQ(::write(pty.master, out.data(), out.size()), static_cast<ssize_t>(out.size()));
  std::vector<uint8_t> in;
  uint8_t buf[3];
  while (in.size() < out.size()) {
    StatusOr<std::size_t> n = (*port)->Read(buf, 1.0);
    ASSERT_TRUE(n.ok());
    ASSERT_GT(*n, 0u) << "timed out with " << in.size() << " bytes";
    EXPECT_LE(*n, sizeof buf);  // never more than asked for
    in.insert(in.end(), buf, buf + *n);
  }
  EXPECT_EQ(in, out);
  StatusOr<std::size_t> none = (*port)->Read(buf, 0.01);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(*none, 0u);  // nothing left: a timeout, not an error

  // Any baud rate is accepted (termios2 BOTHER), e.g. the AX's 117647 bps (code 16).
  EXPECT_TRUE((*port)->SetBaud(117647).ok());
  EXPECT_EQ((*port)->baud_bps(), 117647);
}

TEST(SerialPort, DiscardInputDropsStaleBytes) {
  Pty pty;
  StatusOr<std::unique_ptr<SerialPort>> port = SerialPort::Open(pty.name, 1'000'000);
  ASSERT_TRUE(port.ok());
  const uint8_t stale[] = {1, 2, 3};
  ASSERT_EQ(::write(pty.master, stale, 3), 3);
  ::usleep(20000);
  (*port)->DiscardInput();
  uint8_t buf[8];
  StatusOr<std::size_t> n = (*port)->Read(buf, 0.02);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0u);
}

TEST(SerialPort, OtherEndClosingIsAnErrorNotAHang) {
  auto pty = std::make_unique<Pty>();
  StatusOr<std::unique_ptr<SerialPort>> port = SerialPort::Open(pty->name, 1'000'000);
  ASSERT_TRUE(port.ok());
  ::close(pty->slave);
  pty->slave = -1;
  ::close(pty->master);
  pty->master = -1;
  uint8_t buf[4];
  StatusOr<std::size_t> n = (*port)->Read(buf, 1.0);
  EXPECT_FALSE(n.ok());
  EXPECT_EQ(n.status().code(), StatusCode::kUnavailable);
}

TEST(SerialPort, OpeningAMissingDeviceSaysWhich) {
  StatusOr<std::unique_ptr<SerialPort>> port = SerialPort::Open("/nonexistent/ttyUSB9", 1'000'000);
  ASSERT_FALSE(port.ok());
  EXPECT_NE(port.status().message().find("/nonexistent/ttyUSB9"), std::string::npos);
}

TEST(FtdiLatency, ReadsTheTimerFromSysfsAndAdvisesTheUdevRule) {
  const std::filesystem::path root =
      std::filesystem::temp_directory_path() / ("armplan_sysfs_" + std::to_string(::getpid()));
  std::filesystem::create_directories(root / "bus/usb-serial/devices/ttyUSB3");
  std::ofstream(root / "bus/usb-serial/devices/ttyUSB3/latency_timer") << "16\n";
  EXPECT_EQ(ReadFtdiLatencyTimerMs("/dev/ttyUSB3", root.string()), 16);
  EXPECT_EQ(ReadFtdiLatencyTimerMs("/dev/ttyUSB4", root.string()), std::nullopt);
  EXPECT_EQ(ReadFtdiLatencyTimerMs("/dev/ttyACM0", root.string()), std::nullopt);
  const std::string advice = FtdiLatencyAdvice("ttyUSB3", 16);
  EXPECT_NE(advice.find("16 ms"), std::string::npos);
  EXPECT_NE(advice.find("ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVER==\"ftdi_sio\", "
                        "ATTR{latency_timer}=\"1\""),
            std::string::npos);
  std::filesystem::remove_all(root);
}

// PROTOCOLS.md: one READ round trip of 2 bytes is 8 + 8 = 16 B = 0.16 ms at 1 Mbps, plus delay.
TEST(ReplyTimeout, WireTimePlusDelayPlusAllowance) {
  EXPECT_NEAR(ReplyTimeoutSeconds(8, 8, 10e-6, 0, 0), 0.16e-3, 1e-12);
  EXPECT_NEAR(ReplyTimeoutSeconds(8, 8, 10e-6, 500e-6, 1e-3), 1.66e-3, 1e-12);
}

}  // namespace
}  // namespace armplan::dynamixel
