// The twin's LIDAR: MuJoCo rays agree with the analytic planar scene, and through the REAL
// UrgDriver over the pty Hokuyo emulator (TwinRangeSource behind it) perception finds the
// scene's cylinders where the scene file puts them, within the noise.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <numbers>

#include "drivers/hokuyo/urg_driver.h"
#include "planner/perception/target_detector.h"
#include "tests/drivers/twin/twin_fixture.h"

namespace armplan::twin {
namespace {

// Out of the scan plane and away from every object: turned left, leaning forward, level.
JointVector ArmOutOfTheScanPlane(const ArmModel& model) {
  JointVector q = model.neutral_rad;
  q[0] = 1.2;
  q[1] = 0.9;
  q[2] = std::numbers::pi / 2 - 0.9;
  return q;
}

hokuyo::SceneFile DefaultScene() {
  StatusOr<hokuyo::SceneFile> s =
      hokuyo::LoadSceneFile(armplan::testing::SourcePath("config/scenes/default.yaml"));
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? *s : hokuyo::SceneFile{};
}

TEST(TwinLidar, MujocoRaysAgreeWithTheAnalyticPlanarScene) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const hokuyo::SceneFile scene = DefaultScene();
  StatusOr<std::unique_ptr<Twin>> twin = Twin::Create(model, scene);
  ASSERT_TRUE(twin.ok()) << twin.status().ToString();
  ASSERT_TRUE((*twin)->ResetJoints(ArmOutOfTheScanPlane(model)).ok());
  const hokuyo::SensorParameters sensor;
  int hits = 0;
  for (int step = sensor.amin; step <= sensor.amax; ++step) {
    const double angle = (step - sensor.afrt) * 2 * std::numbers::pi / sensor.ares;
    const double analytic = scene.scene.CastRay(angle);
    const double mujoco = (*twin)->TrueRange(angle);
    if (std::isinf(analytic)) {
      EXPECT_TRUE(std::isinf(mujoco)) << "step " << step << ": " << mujoco;
    } else {
      ++hits;
      EXPECT_NEAR(mujoco, analytic, 1e-6) << "step " << step;
    }
  }
  EXPECT_GT(hits, 300);
}

TEST(TwinLidar, TheArmInTheScanPlaneShadowsWhatIsBehindIt) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const hokuyo::SceneFile scene = testing::OneCylinderScene();
  StatusOr<std::unique_ptr<Twin>> twin = Twin::Create(model, scene);
  ASSERT_TRUE(twin.ok()) << twin.status().ToString();
  // Neutral: the upper arm stands straight up through the scan plane, 0.1 m ahead of the LIDAR.
  ASSERT_TRUE((*twin)->ResetJoints(model.neutral_rad).ok());
  EXPECT_LT((*twin)->TrueRange(0.0), 0.2);
  ASSERT_TRUE((*twin)->ResetJoints(ArmOutOfTheScanPlane(model)).ok());
  EXPECT_NEAR((*twin)->TrueRange(0.0), 0.35 - 0.03, 1e-9);
}

TEST(TwinLidar, CylindersAppearWhereTheSceneSaysThroughTheRealDriver) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const hokuyo::SceneFile scene = DefaultScene();
  StatusOr<std::unique_ptr<Twin>> created = Twin::Create(model, scene);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  std::shared_ptr<Twin> twin(std::move(*created));
  ASSERT_TRUE(twin->ResetJoints(ArmOutOfTheScanPlane(model)).ok());
  twin->AdvanceTo(0.5);  // the cylinders settle on the ground

  char dir[] = "/tmp/armplan_twin_lidar_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string link = std::string(dir) + "/lidar";
  auto emu = hokuyo::Emulator::Start({.link_path = link, .sensor = {}},
                                     std::make_unique<TwinRangeSource>(twin));
  ASSERT_TRUE(emu.ok()) << emu.status().ToString();
  hokuyo::DriverOptions opt;
  opt.port_path = link;
  hokuyo::UrgDriver lidar(opt);
  ASSERT_TRUE(lidar.Connect().ok());
  const perception::TargetDetector detector(model);
  auto check = [&](const perception::LaserScan& scan) {
    ASSERT_EQ(scan.ranges_m.size(), 1081u);
    StatusOr<perception::Detection> d = detector.DetectFit(scan);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    for (const perception::SceneCylinder& c : scene.scene.cylinders) {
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
  };
  for (int i = 0; i < 2; ++i) {
    StatusOr<perception::LaserScan> scan = lidar.GrabScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    check(*scan);
  }
  ASSERT_TRUE(lidar.StartStreaming(3).ok());
  for (int i = 0; i < 3; ++i) {
    StatusOr<perception::LaserScan> scan = lidar.ReadStreamedScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    check(*scan);
  }
  (*emu)->Stop();
  ::rmdir(dir);
}

}  // namespace
}  // namespace armplan::twin
