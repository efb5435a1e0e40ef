// The driver against the emulator over a real pty: handshake, GD, MD with a count and endless,
// clustering, the error statuses for bad parameters, and recovery when the device comes back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "drivers/hokuyo/emulator.h"
#include "drivers/hokuyo/urg_driver.h"

namespace armplan::hokuyo {
namespace {

constexpr double kPi = std::numbers::pi;

perception::PlanarScene TestScene() {
  perception::PlanarScene scene;
  scene.cylinders.push_back({.center_x_m = 0.30, .center_y_m = 0.0, .radius_m = 0.03});
  // A wall on the right only: the left half of the field sees nothing (error code 1).
  scene.walls.push_back({.x1_m = -3, .y1_m = -1.0, .x2_m = 3, .y2_m = -1.0});
  return scene;
}

class EmulatorDriverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir[] = "/tmp/armplan_lidar_XXXXXX";
    ASSERT_NE(::mkdtemp(dir), nullptr);
    dir_ = dir;
    link_ = dir_ + "/lidar";
    StartEmulator();
  }
  void TearDown() override {
    emulator_.reset();
    ::rmdir(dir_.c_str());
  }
  void StartEmulator() {
    NoiseModel exact{.sigma_m = 0, .bias_m = 0, .seed = 1, .max_range_m = 30};
    auto emu = Emulator::Start({.link_path = link_, .sensor = {}},
                               std::make_unique<AnalyticSceneSource>(TestScene(), exact));
    ASSERT_TRUE(emu.ok()) << emu.status().ToString();
    emulator_ = std::move(*emu);
  }
  DriverOptions Options() const {
    DriverOptions opt;
    opt.port_path = link_;
    opt.reply_timeout = std::chrono::milliseconds(1000);
    return opt;
  }

  std::string dir_, link_;
  std::unique_ptr<Emulator> emulator_;
};

// Checks a full-field scan against the scene: every ray, to the emulator's 1 mm quantisation.
void ExpectMatchesScene(const perception::LaserScan& scan) {
  const perception::PlanarScene scene = TestScene();
  ASSERT_EQ(scan.ranges_m.size(), 1081u);
  ASSERT_EQ(scan.ray_status.size(), 1081u);
  EXPECT_NEAR(scan.angle_min_rad, -0.75 * kPi, 1e-12);
  EXPECT_NEAR(scan.angle_max_rad, 0.75 * kPi, 1e-12);
  EXPECT_NEAR(scan.angle_increment_rad, 2 * kPi / 1440, 1e-15);
  EXPECT_NEAR(scan.scan_time_s, 0.025, 1e-12);
  EXPECT_NEAR(scan.time_increment_s, 0.025 / 1440, 1e-15);
  EXPECT_DOUBLE_EQ(scan.range_min_m, 0.023);
  EXPECT_DOUBLE_EQ(scan.range_max_m, 60.0);
  int valid = 0, no_object = 0;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double truth = scene.CastRay(perception::RayAngle(scan, i));
    if (std::isfinite(truth) && truth <= 30) {
      ASSERT_EQ(scan.ray_status[i], perception::RayStatus::kValid) << i;
      ASSERT_NEAR(scan.ranges_m[i], truth, 0.0005 + 1e-9) << i;
      ++valid;
    } else {
      ASSERT_EQ(scan.ray_status[i], perception::RayStatus::kNoObject) << i;
      ASSERT_TRUE(std::isnan(scan.ranges_m[i])) << i;
      ++no_object;
    }
  }
  EXPECT_GT(valid, 400);
  EXPECT_GT(no_object, 300);
  // The front ray hits the cylinder's near side.
  EXPECT_NEAR(scan.ranges_m[540], 0.27, 0.0005);
}

TEST_F(EmulatorDriverTest, HandshakeTakesParametersFromTheSensor) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  const SensorInfo& info = lidar.info();
  EXPECT_EQ(info.dmin_mm, 23);
  EXPECT_EQ(info.dmax_mm, 60000);
  EXPECT_EQ(info.ares, 1440);
  EXPECT_EQ(info.amin, 0);
  EXPECT_EQ(info.amax, 1080);
  EXPECT_EQ(info.afrt, 540);
  EXPECT_EQ(info.scan_rpm, 2400);
  EXPECT_EQ(info.version.at("PROT"), "SCIP 2.0");
  EXPECT_EQ(info.parameters.at("MODL"), "UTM-30LX");
  EXPECT_EQ(info.state.at("LASR"), "OFF");
}

TEST_F(EmulatorDriverTest, GrabScanWithGdMatchesTheScene) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  StatusOr<perception::LaserScan> scan = lidar.GrabScan();
  ASSERT_TRUE(scan.ok()) << scan.status().ToString();
  ExpectMatchesScene(*scan);
  EXPECT_TRUE(perception::ValidateLaserScan(*scan).ok());
  StatusOr<perception::LaserScan> second = lidar.GrabScan();
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_GT(second->sensor_timestamp_ms, scan->sensor_timestamp_ms);
  EXPECT_GT(second->stamp_s, scan->stamp_s);
}

TEST_F(EmulatorDriverTest, CountedMdStreamDeliversExactlyThatManyScans) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.StartStreaming(3).ok());
  std::uint32_t last_ms = 0;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(lidar.streaming());
    StatusOr<perception::LaserScan> scan = lidar.ReadStreamedScan();
    ASSERT_TRUE(scan.ok()) << i << ": " << scan.status().ToString();
    ExpectMatchesScene(*scan);
    if (i > 0) {
      EXPECT_GT(scan->sensor_timestamp_ms, last_ms);
    }
    last_ms = scan->sensor_timestamp_ms;
  }
  EXPECT_FALSE(lidar.streaming());
  const auto more = lidar.ReadStreamedScan();
  ASSERT_FALSE(more.ok());
  EXPECT_EQ(more.status().code(), StatusCode::kFailedPrecondition);
}

TEST_F(EmulatorDriverTest, EndlessMdStreamStopsOnQt) {
  DriverOptions opt = Options();
  opt.cluster = 3;  // 361 rays, each the minimum of its three steps
  UrgDriver lidar(opt);
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.StartStreaming(0).ok());
  for (int i = 0; i < 4; ++i) {
    StatusOr<perception::LaserScan> scan = lidar.ReadStreamedScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    ASSERT_EQ(scan->ranges_m.size(), 361u);
    EXPECT_NEAR(scan->angle_increment_rad, 3 * 2 * kPi / 1440, 1e-15);
    EXPECT_NEAR(scan->angle_min_rad, (1 - 540) * 2 * kPi / 1440, 1e-12);
    EXPECT_NEAR(scan->ranges_m[180], 0.27, 0.0005);  // steps 540..542: the nearest is the front
  }
  ASSERT_TRUE(lidar.StopStreaming().ok());
  EXPECT_FALSE(lidar.streaming());
  StatusOr<perception::LaserScan> single = lidar.GrabScan();  // the link is clean again
  ASSERT_TRUE(single.ok()) << single.status().ToString();
  EXPECT_EQ(single->ranges_m.size(), 361u);
}

TEST_F(EmulatorDriverTest, BadParametersGetTheirErrorStatus) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  const std::pair<const char*, const char*> cases[] = {
      {"GD0540054001\n", "10"},  // laser off
      {"BM\n", "00"},
      {"BM\n", "02"},            // already on
      {"GD0000200001\n", "04"},  // end step beyond AMAX
      {"GD0600050001\n", "05"},  // end before start
      {"GDx000108001\n", "01"},
      {"GD0000x08001\n", "02"},
      {"GD000010800x\n", "03"},
      {"MD00001080010x1\n", "07"},  // interval '0' is fine, count 'x1' is not
      {"MD0000108001x01\n", "06"},
      {"MD000010800100x\n", "07"},
      {"GD00001080\n", "0C"},  // too few parameters
      {"ZZ\n", "0E"},          // undefined command
      {"QT\n", "00"},
  };
  for (const auto& [cmd, expected] : cases) {
    StatusOr<ScipReply> r = lidar.Transact(cmd);
    ASSERT_TRUE(r.ok()) << cmd << r.status().ToString();
    EXPECT_EQ(r->status, expected) << cmd;
  }
}

TEST_F(EmulatorDriverTest, TwoCharGsReadingsAndTagsAreEchoed) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.LaserOn().ok());
  StatusOr<ScipReply> r = lidar.Transact("GS0540054001;probe7\n");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->echo, "GS0540054001;probe7");
  StatusOr<MeasurementData> m = DecodeMeasurement(*r, 2);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->readings.size(), 1u);
  EXPECT_EQ(m->readings[0], 270u);
}

TEST_F(EmulatorDriverTest, GrabScanRecoversWhenTheDeviceComesBack) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.GrabScan().ok());
  emulator_->Stop();  // unplugged: the pty and its link vanish
  StatusOr<perception::LaserScan> gone = lidar.GrabScan();
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), StatusCode::kUnavailable) << gone.status().ToString();
  StartEmulator();  // plugged back in: a new pty behind the same path
  StatusOr<perception::LaserScan> back = lidar.GrabScan();
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ExpectMatchesScene(*back);
  EXPECT_GE(lidar.reconnects(), 1);
}

TEST_F(EmulatorDriverTest, EndlessStreamResumesAfterTheDeviceComesBack) {
  DriverOptions opt = Options();
  opt.reconnect_attempts = 20;  // the emulator restarts while the driver retries
  opt.reconnect_delay = std::chrono::milliseconds(50);
  UrgDriver lidar(opt);
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.StartStreaming(0).ok());
  ASSERT_TRUE(lidar.ReadStreamedScan().ok());
  emulator_->Stop();
  StartEmulator();
  StatusOr<perception::LaserScan> scan = lidar.ReadStreamedScan();
  ASSERT_TRUE(scan.ok()) << scan.status().ToString();
  ExpectMatchesScene(*scan);
  EXPECT_TRUE(lidar.streaming());
  EXPECT_GE(lidar.reconnects(), 1);
}

TEST_F(EmulatorDriverTest, AGarbledReplyIsAskedForAgainAndAPersistentlyGarbledOneIsDataLoss) {
  UrgDriver lidar(Options());
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.GrabScan().ok());  // the laser is on: BM answers "already on" from now
  emulator_->GarbleReplies(2);         // the BM reply and the first GD reply
  StatusOr<perception::LaserScan> scan = lidar.GrabScan();
  ASSERT_TRUE(scan.ok()) << scan.status().ToString();
  ExpectMatchesScene(*scan);
  EXPECT_EQ(lidar.garbled_replies(), 2);
  emulator_->GarbleReplies(100);
  StatusOr<perception::LaserScan> lost = lidar.GrabScan();
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.status().code(), StatusCode::kDataLoss) << lost.status().ToString();
  EXPECT_NE(lost.status().message().find("garbled"), std::string::npos) << lost.status().ToString();
  emulator_->GarbleReplies(0);
  EXPECT_TRUE(lidar.GrabScan().ok());
}

TEST_F(EmulatorDriverTest, ASilentSensorTimesOutAndAfterItsPowerCycleScansAgain) {
  DriverOptions opt = Options();
  opt.reply_timeout = std::chrono::milliseconds(200);
  UrgDriver lidar(opt);
  {
    const Status connected = lidar.Connect();
    ASSERT_TRUE(connected.ok()) << connected.ToString();
  }
  ASSERT_TRUE(lidar.GrabScan().ok());
  emulator_->SetConnected(false);
  StatusOr<perception::LaserScan> silent = lidar.GrabScan();
  ASSERT_FALSE(silent.ok());
  EXPECT_EQ(silent.status().code(), StatusCode::kDeadlineExceeded) << silent.status().ToString();
  emulator_->SetConnected(true);  // back with the laser off, as after a power cycle
  StatusOr<perception::LaserScan> back = lidar.GrabScan();
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ExpectMatchesScene(*back);
}

TEST(EmulatorStart, RejectsAMissingSourceAndABadLink) {
  auto none = Emulator::Start({.link_path = "", .sensor = {}}, nullptr);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), StatusCode::kInvalidArgument);
  auto bad = Emulator::Start({.link_path = "/nonexistent-dir/lidar", .sensor = {}},
                             std::make_unique<AnalyticSceneSource>(TestScene(), NoiseModel{}));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kUnavailable);
}

TEST(SceneFile, LoadsTheDefaultSceneAndRejectsBadKeys) {
  StatusOr<SceneFile> scene =
      LoadSceneFile(std::string(ARMPLAN_SOURCE_DIR) + "/config/scenes/default.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->scene.cylinders.size(), 2u);
  EXPECT_DOUBLE_EQ(scene->noise.sigma_m, 0.01);
  EXPECT_EQ(scene->noise.seed, 42u);

  const auto unknown = ParseSceneYaml("cylinders: [{x_m: 1, y_m: 0, radius_m: 0.1, z_m: 2}]", "t");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("cylinders[0].z_m: unknown key"), std::string::npos);
  const auto negative = ParseSceneYaml("cylinders: [{x_m: 1, y_m: 0, radius_m: -0.1}]", "t");
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.status().message().find("radius_m: expected a finite number > 0"),
            std::string::npos);
  EXPECT_FALSE(ParseSceneYaml("walls: {x1_m: 0}", "t").ok());
  EXPECT_EQ(LoadSceneFile("/nonexistent.yaml").status().code(), StatusCode::kNotFound);
}

TEST(AnalyticSceneSource, NoiseHasTheConfiguredBiasAndSigma) {
  perception::PlanarScene wall;
  wall.walls.push_back({.x1_m = 1.0, .y1_m = -5, .x2_m = 1.0, .y2_m = 5});
  AnalyticSceneSource source(wall, {.sigma_m = 0.01, .bias_m = 0.02, .seed = 3, .max_range_m = 30});
  SensorParameters sensor;
  std::vector<std::uint32_t> readings;
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int scan = 0; scan < 20; ++scan) {
    source.Measure(scan * 0.025, sensor, &readings);
    for (int k = 500; k <= 580; ++k) {  // near the front, where the wall is ~1 m away
      const double angle = (k - 540) * 2 * kPi / 1440;
      const double err = readings[static_cast<std::size_t>(k)] / 1000.0 - 1.0 / std::cos(angle);
      sum += err;
      sum2 += err * err;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.02, 0.002);
  EXPECT_NEAR(sd, 0.01, 0.0015);
  EXPECT_EQ(readings[0], 1u);  // step 0 looks at -135 degrees: nothing there, code 1
}

}  // namespace
}  // namespace armplan::hokuyo
