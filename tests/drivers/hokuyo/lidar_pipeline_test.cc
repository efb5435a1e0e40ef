// End to end over a real pty: the emulator serving config/scenes/default.yaml, the driver reading
// GD and MD scans, and perception finding the scene's cylinders in the arm frame.
#include <gtest/gtest.h>
#include <unistd.h>

#include "drivers/hokuyo/emulator.h"
#include "drivers/hokuyo/urg_driver.h"
#include "planner/perception/target_detector.h"
#include "planner/perception/target_tracker.h"
#include "tests/planner/test_model.h"

namespace armplan::hokuyo {
namespace {

TEST(LidarPipeline, DefaultSceneCylindersAreFoundThroughThePty) {
  char dir[] = "/tmp/armplan_pipeline_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string link = std::string(dir) + "/lidar";
  StatusOr<SceneFile> scene =
      LoadSceneFile(armplan::testing::SourcePath("config/scenes/default.yaml"));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto emu = Emulator::Start({.link_path = link, .sensor = {}},
                             std::make_unique<AnalyticSceneSource>(scene->scene, scene->noise));
  ASSERT_TRUE(emu.ok()) << emu.status().ToString();

  DriverOptions opt;
  opt.port_path = link;
  UrgDriver lidar(opt);
  {
    const Status s = lidar.Connect();
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  const ArmModel model = armplan::testing::ReferenceModel();
  const perception::TargetDetector detector(model);
  perception::TargetTracker tracker;

  auto check = [&](const perception::LaserScan& scan) {
    StatusOr<perception::Detection> d = detector.DetectFit(scan);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    for (const perception::SceneCylinder& c : scene->scene.cylinders) {
      const Eigen::Vector2d truth(c.center_x_m, c.center_y_m);
      const perception::Target* best = nullptr;
      for (const perception::Target& t : d->targets) {
        if (!best || (t.center_sensor_m - truth).norm() < (best->center_sensor_m - truth).norm()) {
          best = &t;
        }
      }
      ASSERT_NE(best, nullptr);
      EXPECT_EQ(best->shape, perception::TargetShape::kCircle);
      EXPECT_LT((best->center_sensor_m - truth).norm(), 0.010);
      EXPECT_NEAR(best->radius_m, c.radius_m, 0.010);
    }
    // The nearer cylinder (0.25 m from the yaw axis) is the one to grab.
    ASSERT_NE(d->chosen(), nullptr);
    EXPECT_LT((d->chosen()->center_arm_m - Eigen::Vector2d(0.25, 0.06)).norm(), 0.010);
    tracker.Update(*d, scan.stamp_s);
  };
  for (int i = 0; i < 3; ++i) {
    StatusOr<perception::LaserScan> scan = lidar.GrabScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    check(*scan);
  }
  ASSERT_TRUE(lidar.StartStreaming(5).ok());
  for (int i = 0; i < 5; ++i) {
    StatusOr<perception::LaserScan> scan = lidar.ReadStreamedScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    check(*scan);
  }
  // Eight scans of a still scene: a steady track per cylinder, nearly at rest (the box may be
  // tracked too: its corner fits a wide circle).
  for (const perception::SceneCylinder& c : scene->scene.cylinders) {
    const Eigen::Vector2d arm_xy = detector.SensorToArm({c.center_x_m, c.center_y_m});
    const perception::Track* t = tracker.Nearest(arm_xy);
    ASSERT_NE(t, nullptr);
    EXPECT_LT((t->position_m() - arm_xy).norm(), 0.006);
    EXPECT_EQ(t->hits, 8);
    EXPECT_LT(t->velocity_m_per_s().norm(), 0.25);
  }
  (*emu)->Stop();
  ::rmdir(dir);
}

}  // namespace
}  // namespace armplan::hokuyo
