// The driver on a hostile link: a scripted fake sensor on a pty that glues garbage to its echoes,
// sends junk blocks and a corrupted copy of each scan first, and dribbles bytes in small chunks.
// The driver must still hand out exactly the right scan.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "drivers/hokuyo/scip.h"
#include "drivers/hokuyo/urg_driver.h"

namespace armplan::hokuyo {
namespace {

class FakeSensor {
 public:
  FakeSensor() {
    termios tio{};
    ::cfmakeraw(&tio);
    char name[256] = {};
    ok_ = ::openpty(&master_, &slave_, name, &tio, nullptr) == 0;
    path_ = name;
    if (ok_) thread_ = std::thread([this] { Serve(); });
  }
  ~FakeSensor() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (ok_) {
      ::close(slave_);
      ::close(master_);
    }
  }
  bool ok() const { return ok_; }
  const std::string& path() const { return path_; }
  static std::uint32_t ReadingMm(int step) { return 500 + static_cast<std::uint32_t>(step) * 3; }

 private:
  void Dribble(const std::string& bytes) {
    for (std::size_t i = 0; i < bytes.size(); i += 7) {
      const std::string chunk = bytes.substr(i, 7);
      if (::write(master_, chunk.data(), chunk.size()) < 0) return;
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
  }
  void Reply(const std::string& line) {
    const std::string junk = "\x07\xfe#";  // line noise glued to the echo
    std::string out;
    if (line == "QT" || line == "BM") {
      out = EncodeReply(line, "00", {});
    } else if (line == "VV") {
      out = EncodeKeyValueReply(line, "00", {{"VEND", "fake"}, {"PROT", "SCIP 2.0"}});
    } else if (line == "PP") {
      out = EncodeKeyValueReply(line, "00",
                                {{"MODL", "UTM-30LX"},
                                 {"DMIN", "23"},
                                 {"DMAX", "60000"},
                                 {"ARES", "1440"},
                                 {"AMIN", "0"},
                                 {"AMAX", "1080"},
                                 {"AFRT", "540"},
                                 {"SCAN", "2400"}});
    } else if (line == "II") {
      out = EncodeKeyValueReply(line, "00", {{"LASR", "OFF"}});
    } else if (line == "GD0000108001") {
      std::string data;
      for (int s = 0; s <= 1080; ++s) data += EncodeValue(ReadingMm(s), 3);
      std::vector<std::string> lines{EncodeValue(4242, 4)};
      for (std::string& l : SplitDataLines(data)) lines.push_back(l);
      const std::string good = EncodeReply(line, "00", lines);
      std::string bad = good;
      bad[40] = static_cast<char>(bad[40] == '0' ? '1' : '0');  // breaks one data line's sum
      out = "zz junk\n\n" + junk + bad + junk + good;
    } else {
      out = EncodeReply(line, "0E", {});
    }
    Dribble(junk + out);
  }
  void Serve() {
    std::string line;
    char buf[256];
    while (!stop_) {
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 10) <= 0) continue;
      const ssize_t n = ::read(master_, buf, sizeof buf);
      for (ssize_t i = 0; i < n; ++i) {
        if (buf[i] == '\n') {
          Reply(line);
          line.clear();
        } else {
          line += buf[i];
        }
      }
    }
  }

  int master_ = -1, slave_ = -1;
  bool ok_ = false;
  std::string path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

TEST(DriverNoisyLink, GarbageCorruptionAndDribbledBytesStillGiveTheExactScan) {
  FakeSensor sensor;
  ASSERT_TRUE(sensor.ok());
  DriverOptions opt;
  opt.port_path = sensor.path();
  opt.reply_timeout = std::chrono::milliseconds(3000);
  UrgDriver lidar(opt);
  const Status connected = lidar.Connect();
  ASSERT_TRUE(connected.ok()) << connected.ToString();
  EXPECT_EQ(lidar.info().ares, 1440);
  for (int k = 0; k < 2; ++k) {
    StatusOr<perception::LaserScan> scan = lidar.GrabScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    ASSERT_EQ(scan->ranges_m.size(), 1081u);
    EXPECT_EQ(scan->sensor_timestamp_ms, 4242u);
    for (int s = 0; s <= 1080; ++s) {
      ASSERT_DOUBLE_EQ(scan->ranges_m[static_cast<std::size_t>(s)],
                       FakeSensor::ReadingMm(s) / 1000.0)
          << s;
    }
  }
  // An unknown command gets its status back through the same noise.
  StatusOr<ScipReply> r = lidar.Transact("XY\n");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->status, "0E");
}

}  // namespace
}  // namespace armplan::hokuyo
