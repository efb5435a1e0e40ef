// Proves the calibration: it recovers a deliberately perturbed model from noisy samples within
// its stated uncertainty, refuses degenerate sample sets with a useful message, writes a config
// that loads and round-trips, and reads the CSV format of docs/CALIBRATION.md.
#include "planner/calibration/calibration.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <sstream>

#include "planner/model/arm_config.h"
#include "planner/model/servo_map.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

using P = calibration::CalibrationParam;

// The perturbation the arm "really" has relative to the config.
struct Truth {
  ArmModel model;                      // geometry and mount of the real arm
  std::array<double, 3> offset_rad{};  // true angle = commanded + offset
};

class CalibrationTest : public ::testing::Test {
 protected:
  CalibrationTest() : nominal_(testing::ReferenceModel()) {
    truth_.model = nominal_;
    ArmGeometry& g = truth_.model.geometry;
    g.shoulder_offset_m += 0.004;
    g.shoulder_elevation_rad -= 0.03;
    g.upper_arm_m -= 0.005;
    g.forearm_m += 0.003;
    truth_.model.lidar_mount.x_m += 0.012;
    truth_.model.lidar_mount.y_m -= 0.009;
    truth_.model.lidar_mount.yaw_rad += 0.025;
    truth_.offset_rad = {0.02, -0.035, 0.018};
  }

  double Uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(rng_); }
  double Gauss(double sigma) { return std::normal_distribution<>(0, sigma)(rng_); }

  // Commanded joints spread over most of each range; observations from the truth plus noise.
  std::vector<calibration::CalibrationSample> Samples(int n_base, int n_lidar, double sigma_base_m,
                                                      double sigma_lidar_m) {
    std::vector<calibration::CalibrationSample> out;
    const auto jaw = nominal_.JawOpeningRange();
    for (int i = 0; i < n_base + n_lidar; ++i) {
      calibration::CalibrationSample s;
      for (int j = 0; j < 4; ++j) {
        s.joints_rad[j] = 0.8 * Uniform(nominal_.joints[j].min_rad, nominal_.joints[j].max_rad);
      }
      s.jaw_opening_m = Uniform(jaw[0], jaw[1]);
      s.frame = i < n_base ? calibration::SampleFrame::kArmBase : calibration::SampleFrame::kLidar;
      calibration::CalibrationSample physical = s;
      for (int j = 0; j < 3; ++j) physical.joints_rad[j] += truth_.offset_rad[j];
      s.observed_m = calibration::PredictObservation(truth_.model, physical);
      const double sigma =
          s.frame == calibration::SampleFrame::kArmBase ? sigma_base_m : sigma_lidar_m;
      s.observed_m.x() += Gauss(sigma);
      s.observed_m.y() += Gauss(sigma);
      if (s.frame == calibration::SampleFrame::kArmBase) s.observed_m.z() += Gauss(sigma);
      out.push_back(s);
    }
    return out;
  }

  double TrueValue(P p) const {
    const ArmModel& m = truth_.model;
    switch (p) {
      case P::kShoulderOffset:
        return m.geometry.shoulder_offset_m;
      case P::kShoulderElevation:
        return m.geometry.shoulder_elevation_rad;
      case P::kUpperArm:
        return m.geometry.upper_arm_m;
      case P::kForearm:
        return m.geometry.forearm_m;
      case P::kPalmReach:
        return m.geometry.gripper.palm_reach_m;
      case P::kBaseYawZero:
        return truth_.offset_rad[0];
      case P::kShoulderZero:
        return truth_.offset_rad[1];
      case P::kElbowZero:
        return truth_.offset_rad[2];
      case P::kLidarX:
        return m.lidar_mount.x_m;
      case P::kLidarY:
        return m.lidar_mount.y_m;
      case P::kLidarYaw:
        return m.lidar_mount.yaw_rad;
      case P::kHeldTubeTilt:
        return 0;  // no held-tube samples here
    }
    return 0;
  }

  ArmModel nominal_;
  Truth truth_;
  std::mt19937_64 rng_{7'2026'1213};
};

TEST_F(CalibrationTest, PredictionAgreesWithTheForwardKinematics) {
  const kinematics::ArmKinematics kin(nominal_);
  for (int i = 0; i < 1000; ++i) {
    calibration::CalibrationSample s;
    for (int j = 0; j < 4; ++j) {
      s.joints_rad[j] = Uniform(nominal_.joints[j].min_rad, nominal_.joints[j].max_rad);
    }
    s.jaw_opening_m = Uniform(0.01, 0.1);
    const Eigen::Vector3d g =
        kin.GripperCenter(s.joints_rad, nominal_.GripperReachFromJawOpening(s.jaw_opening_m));
    EXPECT_LE((calibration::PredictObservation(nominal_, s) - g).norm(), 1e-12);
    s.frame = calibration::SampleFrame::kLidar;
    const MountTransform& t = nominal_.lidar_mount;
    const Eigen::Vector2d in_lidar =
        Eigen::Rotation2Dd(-t.yaw_rad) * (g.head<2>() - Eigen::Vector2d(t.x_m, t.y_m));
    const Eigen::Vector3d pred = calibration::PredictObservation(nominal_, s);
    EXPECT_LE((pred.head<2>() - in_lidar).norm(), 1e-12);
    EXPECT_EQ(pred.z(), 0.0);
  }
}

TEST_F(CalibrationTest, RecoversAPerturbedModelWithinItsStatedUncertainty) {
  // 0.5 mm measurement noise in the base frame (a jig / tape), 2 mm on LIDAR circle centres.
  const std::vector<calibration::CalibrationSample> samples = Samples(40, 30, 0.5e-3, 2e-3);
  const StatusOr<calibration::CalibrationReport> rep = Calibrate(nominal_, samples);
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  // D0 is held by default; the held tube's lean has no held-tube samples here.
  EXPECT_EQ(rep->num_fitted, calibration::kNumCalibrationParams - 2);
  // Stated tolerance: lengths within 1 mm, angles within 5 mrad, and within 4 sigma.
  for (const calibration::CalibrationParameterEstimate& e : rep->parameters) {
    if (e.param == P::kPalmReach || e.param == P::kHeldTubeTilt) {
      EXPECT_FALSE(e.fitted);
      continue;
    }
    ASSERT_TRUE(e.fitted) << calibration::CalibrationParamName(e.param);
    const bool angle = e.param == P::kShoulderElevation || e.param == P::kBaseYawZero ||
                       e.param == P::kShoulderZero || e.param == P::kElbowZero ||
                       e.param == P::kLidarYaw;
    const double err = std::abs(e.estimate - TrueValue(e.param));
    EXPECT_LE(err, angle ? 5e-3 : 1e-3) << calibration::CalibrationParamName(e.param);
    EXPECT_LE(err, 4 * e.sigma) << calibration::CalibrationParamName(e.param) << " sigma "
                                << e.sigma;
    EXPECT_GT(e.sigma, 0) << calibration::CalibrationParamName(e.param);
    EXPECT_LT(e.sigma, angle ? 5e-3 : 2e-3) << calibration::CalibrationParamName(e.param);
  }
  // The nominal model is centimetres off; the fitted one is at the noise level.
  EXPECT_GT(rep->rms_before_m, 5e-3);
  EXPECT_LT(rep->rms_after_m, 2e-3);
  EXPECT_GT(rep->rms_after_m, 0.3e-3);
  EXPECT_LT(rep->rms_after_rounding_m, rep->rms_after_m + 1e-3);
  EXPECT_GT(rep->condition_number, 1);
  EXPECT_LE(rep->condition_number, calibration::CalibrationOptions{}.max_condition_number);
  // Zero offsets land in the ticks: the true offset, rounded, within one tick.
  const double rpt = nominal_.servo.rad_per_tick();
  for (int j = 0; j < 3; ++j) {
    for (std::size_t k = 0; k < nominal_.joints[j].servos.size(); ++k) {
      const ServoSpec& before = nominal_.joints[j].servos[k];
      const ServoSpec& after = rep->model.joints[j].servos[k];
      const double expected =
          before.zero_offset_ticks - before.direction * truth_.offset_rad[j] / rpt;
      EXPECT_LE(std::abs(after.zero_offset_ticks - expected), 1.0) << JointName(j) << " " << k;
    }
  }
  EXPECT_GE(rep->servo_offsets.size(), 5u);  // base, both shoulder and both elbow servos
  const std::string summary = rep->Summary();
  EXPECT_NE(summary.find("geometry.upper_arm_m"), std::string::npos) << summary;
  EXPECT_NE(summary.find("residual RMS: before"), std::string::npos) << summary;
  EXPECT_NE(summary.find("zero_offset_ticks"), std::string::npos) << summary;
}

TEST_F(CalibrationTest, BaseFrameSamplesAloneLeaveTheMountAsItWas) {
  const StatusOr<calibration::CalibrationReport> rep =
      Calibrate(nominal_, Samples(40, 0, 0.3e-3, 0));
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_EQ(rep->num_fitted, 7);
  EXPECT_FALSE(rep->parameters[static_cast<int>(P::kLidarX)].fitted);
  EXPECT_EQ(rep->model.lidar_mount.x_m, nominal_.lidar_mount.x_m);
  EXPECT_NEAR(rep->model.geometry.upper_arm_m, truth_.model.geometry.upper_arm_m, 1e-3);
  EXPECT_NE(rep->Summary().find("(held)"), std::string::npos);
}

TEST_F(CalibrationTest, DegenerateSampleSetsAreRefusedWithWhatWouldHelp) {
  const StatusOr<calibration::CalibrationReport> few = Calibrate(nominal_, Samples(4, 0, 0, 0));
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(few.status().message().find("too few samples"), std::string::npos)
      << few.status().message();

  std::vector<calibration::CalibrationSample> one_pose = Samples(1, 0, 0, 0);
  for (int i = 0; i < 30; ++i) one_pose.push_back(one_pose.front());
  const StatusOr<calibration::CalibrationReport> same = Calibrate(nominal_, one_pose);
  ASSERT_FALSE(same.ok());
  EXPECT_NE(same.status().message().find("pose"), std::string::npos) << same.status().message();
  EXPECT_NE(same.status().message().find("move base_yaw"), std::string::npos);

  // Level gripper only (shoulder + elbow = pi/2) at one jaw opening: D0 and |A| cos(alpha) both
  // shift r by a constant, |C_new| and |A| sin(alpha) both shift z: unidentifiable.
  std::vector<calibration::CalibrationSample> level = Samples(40, 0, 0, 0);
  for (calibration::CalibrationSample& s : level) {
    s.joints_rad[2] = std::numbers::pi / 2 - s.joints_rad[1];
    s.jaw_opening_m = 0.05;
    s.observed_m = calibration::PredictObservation(truth_.model, s);
  }
  const StatusOr<calibration::CalibrationReport> flat = Calibrate(nominal_, level);
  ASSERT_FALSE(flat.ok());
  EXPECT_EQ(flat.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(flat.status().message().find("cannot be told apart"), std::string::npos)
      << flat.status().message();
  EXPECT_NE(flat.status().message().find("to identify them"), std::string::npos);

  // LIDAR samples alone see no heights: |A| and alpha (the shoulder's height) are lost.
  const StatusOr<calibration::CalibrationReport> lidar_only =
      Calibrate(nominal_, Samples(0, 40, 0, 2e-3));
  ASSERT_FALSE(lidar_only.ok());
  EXPECT_NE(lidar_only.status().message().find("geometry.shoulder"), std::string::npos)
      << lidar_only.status().message();
  EXPECT_NE(lidar_only.status().message().find("arm-base-frame samples"), std::string::npos);

  // The level set is fine once the link lengths are held at the config's values.
  calibration::CalibrationOptions hold;
  hold.fit_link_lengths = false;
  hold.fit_shoulder_elevation = false;
  const StatusOr<calibration::CalibrationReport> held = Calibrate(nominal_, level, hold);
  EXPECT_TRUE(held.ok()) << held.status().ToString();
}

// LIDAR samples alone cannot place the shoulder (refused above); with priors on |A| and alpha
// the fit keeps them within their prior of the config while the rest is still recovered, and the
// report's RMS and residual count are the samples' only.
TEST_F(CalibrationTest, PriorsKeepWhatTheSamplesCannotSeeNearTheConfig) {
  const std::vector<calibration::CalibrationSample> samples = Samples(0, 40, 0, 1e-3);
  calibration::CalibrationOptions o;
  o.prior_sigma[static_cast<int>(P::kShoulderOffset)] = 0.005;
  o.prior_sigma[static_cast<int>(P::kShoulderElevation)] = 0.05;
  o.prior_sigma[static_cast<int>(P::kBaseYawZero)] = 0.05;
  o.prior_noise_m = 1e-3;
  const StatusOr<calibration::CalibrationReport> rep = Calibrate(nominal_, samples, o);
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_EQ(rep->num_residuals, 80);
  EXPECT_LT(rep->rms_after_m, 2e-3);
  const auto& a = rep->parameters[static_cast<int>(P::kShoulderOffset)];
  EXPECT_TRUE(a.fitted);
  EXPECT_LT(std::abs(a.estimate - nominal_.geometry.shoulder_offset_m), 3 * 0.005);
  EXPECT_NEAR(rep->model.lidar_mount.x_m, truth_.model.lidar_mount.x_m, 3e-3);
  EXPECT_NEAR(rep->model.geometry.upper_arm_m, truth_.model.geometry.upper_arm_m, 3e-3);
  // A negative prior is refused with what was expected.
  o.prior_sigma[static_cast<int>(P::kUpperArm)] = -1;
  const StatusOr<calibration::CalibrationReport> bad = Calibrate(nominal_, samples, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("expected >= 0"), std::string::npos);
}

// A zero offset that takes a joint limit past the servo's ticks narrows the limit (and says so)
// instead of leaving a config that does not validate.
TEST_F(CalibrationTest, LimitsPastTheServosTicksAreNarrowed) {
  ArmModel m = nominal_;
  JointSpec& elbow = m.joints[2];
  const double rad_per_tick = m.servo.rad_per_tick();
  // The limit at the servo's last tick, then the zero moved 20 ticks towards it.
  elbow.max_rad = (m.servo.max_ticks - m.servo.center_ticks - elbow.servos[0].zero_offset_ticks) *
                  rad_per_tick * elbow.servos[0].direction;
  if (elbow.max_rad < 0) elbow.max_rad = -elbow.max_rad;
  const double limit_before = elbow.max_rad;
  for (ServoSpec& s : elbow.servos) s.zero_offset_ticks += 20 * s.direction;
  std::vector<std::string> notes;
  calibration::NarrowJointLimitsToTicks(&m, &notes);
  EXPECT_TRUE(m.Validate().ok()) << m.Validate().ToString();
  EXPECT_LT(m.joints[2].max_rad, limit_before);
  ASSERT_FALSE(notes.empty());
  EXPECT_NE(notes.front().find("joints.elbow"), std::string::npos) << notes.front();
}

TEST_F(CalibrationTest, TheWrittenConfigLoadsAndRoundTrips) {
  const StatusOr<calibration::CalibrationReport> rep =
      Calibrate(nominal_, Samples(40, 30, 0.5e-3, 2e-3));
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("armplan_calibrated_" + std::to_string(::getpid()) + ".yaml"))
                               .string();
  ASSERT_TRUE(SaveArmModel(rep->model, path).ok());
  const StatusOr<ArmModel> back = LoadArmModel(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(ArmModelToYaml(*back), ArmModelToYaml(rep->model));
  EXPECT_EQ(back->geometry.upper_arm_m, rep->model.geometry.upper_arm_m);
  EXPECT_EQ(back->joints[1].servos[1].zero_offset_ticks,
            rep->model.joints[1].servos[1].zero_offset_ticks);
  // The loaded model predicts the samples as well as the report says (offsets now in ticks).
  const double rpt = back->servo.rad_per_tick();
  double ssr = 0;
  int rows = 0;
  for (const calibration::CalibrationSample& s : Samples(40, 0, 0, 0)) {
    // The same physical pose, commanded through the old and through the new config's ticks.
    calibration::CalibrationSample physical = s;
    for (int j = 0; j < 3; ++j) physical.joints_rad[j] += truth_.offset_rad[j];
    calibration::CalibrationSample commanded = s;
    for (int j = 0; j < 3; ++j) {
      const ServoSpec& a = nominal_.joints[j].servos[0];
      const ServoSpec& b = back->joints[j].servos[0];
      commanded.joints_rad[j] += -a.direction * (b.zero_offset_ticks - a.zero_offset_ticks) * rpt;
    }
    ssr += (calibration::PredictObservation(*back, commanded) -
            calibration::PredictObservation(truth_.model, physical))
               .squaredNorm();
    rows += 3;
  }
  EXPECT_LT(std::sqrt(ssr / rows), 2e-3);
}

TEST_F(CalibrationTest, CsvSamplesParseInRadiansOrTicksAndErrorsNameTheLine) {
  const std::string text =
      "# commanded joints and what the tape said\n"
      "frame,base_yaw_rad,shoulder_ticks,elbow_rad,jaw_opening_m,x_m,y_m,z_m\n"
      "base, 0.1, 600, 1.2, 0.05, 0.25, 0.03, 0.11\n"
      "lidar,-0.4, 512, 0.9, 0.06, 0.31,-0.12,\n";
  const StatusOr<std::vector<calibration::CalibrationSample>> s =
      calibration::ParseCalibrationCsv(text, "t.csv", nominal_);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), 2u);
  EXPECT_EQ((*s)[0].frame, calibration::SampleFrame::kArmBase);
  EXPECT_EQ((*s)[0].joints_rad[0], 0.1);
  EXPECT_NEAR((*s)[0].joints_rad[1],
              TicksToJoint(nominal_.servo, nominal_.joints[1].servos[0], 600), 1e-15);
  EXPECT_GT((*s)[0].joints_rad[1], 0.4);
  EXPECT_EQ((*s)[0].observed_m, Eigen::Vector3d(0.25, 0.03, 0.11));
  EXPECT_EQ((*s)[1].frame, calibration::SampleFrame::kLidar);
  EXPECT_EQ((*s)[1].joints_rad[1], 0.0);
  EXPECT_EQ((*s)[1].jaw_opening_m, 0.06);

  auto error = [&](const std::string& t) {
    const auto r = calibration::ParseCalibrationCsv(t, "bad.csv", nominal_);
    return r.ok() ? std::string("ok") : r.status().message();
  };
  const std::string header =
      "frame,base_yaw_rad,shoulder_rad,elbow_rad,jaw_opening_m,x_m,y_m,z_m\n";
  EXPECT_NE(error(header + "base,0,0,0,0.05,0.2,abc,0.1\n")
                .find("bad.csv:2: y_m: expected a "
                      "finite number, got \"abc\""),
            std::string::npos);
  EXPECT_NE(error(header + "robot,0,0,0,0.05,0.2,0,0.1\n").find("frame: expected"),
            std::string::npos);
  EXPECT_NE(error(header + "base,0,0,0,0.05,0.2\n").find("expected 8 fields, got 6"),
            std::string::npos);
  EXPECT_NE(error("frame,x_m,y_m,z_m,knee_rad\n").find("unknown column \"knee_rad\""),
            std::string::npos);
  EXPECT_NE(error("frame,x_m,y_m,z_m,base_yaw_rad,shoulder_rad,jaw_opening_m\n").find("elbow_rad"),
            std::string::npos);
  EXPECT_NE(error("").find("expected a header row"), std::string::npos);
}

}  // namespace
}  // namespace armplan
