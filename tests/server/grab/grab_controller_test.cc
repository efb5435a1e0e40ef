// The grab state machine against the emulated AX-18A bus and the emulated UTM-30LX, both on real
// ptys, in real time: a full grab, a refused unreachable target, a miss retried then reported,
// Stop mid-motion, a servo lost mid-grab, a concurrent Grab refused, idle snapshots sharing one
// servo read, and re-planning when the target moves.
#include "server/grab/grab_controller.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "drivers/hokuyo/emulator.h"
#include "drivers/hokuyo/urg_driver.h"
#include "tests/server/grab/arm_on_pty.h"

namespace armplan::grab {
namespace {

// Where the emulated scene puts the cylinder once the grab has released it (the emulator has no
// physics: the test moves it there), LIDAR frame.
struct PlacedCylinder {
  std::atomic<bool> placed{false};
  std::atomic<double> x_m{0}, y_m{0};
};

// One cylinder in the LIDAR frame; once `moved` is set it sits `moved_x_m` further out; once
// `placed->placed` is set it stands at the place point.
class MovingCylinder : public hokuyo::RangeSource {
 public:
  MovingCylinder(double x_m, double y_m, double radius_m, double moved_x_m,
                 std::atomic<bool>* moved, PlacedCylinder* placed)
      : x_m_(x_m),
        y_m_(y_m),
        radius_m_(radius_m),
        dx_m_(moved_x_m),
        moved_(moved),
        placed_(placed) {}
  void Measure(double scan_start_s, const hokuyo::SensorParameters& sensor,
               std::vector<std::uint32_t>* readings) override {
    perception::PlanarScene scene;
    if (placed_->placed.load()) {
      scene.cylinders.push_back({placed_->x_m.load(), placed_->y_m.load(), radius_m_});
    } else {
      scene.cylinders.push_back({x_m_ + (moved_->load() ? dx_m_ : 0.0), y_m_, radius_m_});
    }
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    hokuyo::AnalyticSceneSource(scene, {.sigma_m = 0.002, .seed = 7})
        .Measure(scan_start_s, sensor, readings);
  }

 private:
  double x_m_, y_m_, radius_m_;
  double dx_m_;
  std::atomic<bool>* moved_;
  PlacedCylinder* placed_;
};

// The target cylinder: 0.35 m in front of the LIDAR = 0.25 m in front of the arm's yaw axis.
constexpr double kTargetLidarXM = 0.35, kTargetRadiusM = 0.015;

class GrabControllerTest : public testing::ArmOnPty {
 protected:
  void StartLidar(double moved_x_m = 0) {
    StatusOr<std::unique_ptr<hokuyo::Emulator>> emu = hokuyo::Emulator::Start(
        {}, std::make_unique<MovingCylinder>(kTargetLidarXM, 0.0, kTargetRadiusM, moved_x_m,
                                             &target_moved_, &placed_));
    ASSERT_TRUE(emu.ok()) << emu.status().ToString();
    lidar_emulator_ = std::move(*emu);
    lidar_ = std::make_unique<hokuyo::UrgDriver>(
        hokuyo::DriverOptions{.port_path = lidar_emulator_->device_path()});
    ASSERT_TRUE(lidar_->Connect().ok());
    scans_ = std::make_unique<UrgScanSource>(*lidar_, lidar_mutex_);
  }
  // The emulated servos move in the emulator thread's real time: on a loaded machine a joint can
  // lag by a few tenths of a radian without anything being wrong. These tests are about the
  // state machine; executor_test covers the tracking bound itself.
  static GrabOptions Tolerant() {
    GrabOptions o;
    o.executor.max_tracking_error_rad = 0.8;
    o.executor.settle_timeout_s = 3.0;
    return o;
  }
  void MakeController(GrabOptions options = Tolerant()) {
    StatusOr<std::unique_ptr<GrabController>> c =
        GrabController::Create(model_, *io_, scans_.get(), clock_, options);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    controller_ = std::move(*c);
    controller_->SetLogger([](const std::string&) {});
  }
  void SetUp() override {
    ArmOnPty::SetUp();
    StartLidar();
  }
  void HomeArm() {
    StatusOr<GrabResult> home = controller_->Home({});
    ASSERT_TRUE(home.ok()) << home.status().ToString();
    ASSERT_EQ(home->outcome, GrabOutcome::kSucceeded) << home->message;
  }
  // An object between the fingers as wide as the target.
  void ObjectOfTargetWidth() {
    const auto& spec = model_.joint(Joint::kGripper).servos.front();
    PutObjectInGripper(JointToTicksExact(model_.servo, spec,
                                         model_.GripperAngleFromJawOpening(2 * kTargetRadiusM)));
  }
  // Every event of one call, in order (the sink runs on the grabbing thread).
  struct Recorder {
    std::mutex mutex;
    std::vector<GrabEvent> events;
    EventSink Sink() {
      return [this](const GrabEvent& e) {
        std::lock_guard<std::mutex> lock(mutex);
        events.push_back(e);
      };
    }
    std::vector<std::string> Conditions() {
      std::lock_guard<std::mutex> lock(mutex);
      std::vector<std::string> out;
      for (const GrabEvent& e : events)
        out.push_back(std::string(GrabStateName(e.state)) + ":" + e.condition);
      return out;
    }
  };
  static std::string Join(const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += x + " ";
    return s;
  }

  SteadyClock clock_;
  std::atomic<bool> target_moved_{false};
  PlacedCylinder placed_;
  // The released cylinder appears at place_arm_m (arm frame; the LIDAR sits 0.10 m behind the
  // yaw axis) when the grab leaves RELEASE, or at offset_m from it.
  void PlaceOnRelease(const GrabEvent& e, const Eigen::Vector2d& place_arm_m,
                      const Eigen::Vector2d& offset_m = Eigen::Vector2d::Zero()) {
    if (e.condition != "released") return;
    placed_.x_m = place_arm_m.x() + offset_m.x() + 0.10;
    placed_.y_m = place_arm_m.y() + offset_m.y();
    placed_.placed = true;
  }
  std::unique_ptr<hokuyo::Emulator> lidar_emulator_;
  std::unique_ptr<hokuyo::UrgDriver> lidar_;
  std::mutex lidar_mutex_;
  std::unique_ptr<UrgScanSource> scans_;
  std::unique_ptr<GrabController> controller_;
};

TEST_F(GrabControllerTest, GrabsTheNearestCylinderPlacesItAndReturnsToNeutral) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  Recorder rec;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(Eigen::Vector3d(0.20, 0.12, 0)),
                                             [&](const GrabEvent& e) {
                                               rec.Sink()(e);
                                               PlaceOnRelease(e, {0.20, 0.12});
                                             });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kSucceeded) << r->message << "\n" << Join(rec.Conditions());
  EXPECT_EQ(r->grip_attempts, 1);
  const std::vector<std::string> expected = {"APPROACH:grab_accepted",      "GRIP:at_grasp_pose",
                                             "LIFT:load_threshold_reached", "PLACE:lifted",
                                             "RELEASE:at_place_position",   "NEUTRAL:released",
                                             "NEUTRAL:placed_upright",      "NEUTRAL:at_neutral"};
  EXPECT_EQ(rec.Conditions(), expected) << Join(rec.Conditions());
  ASSERT_FALSE(rec.events.empty());
  EXPECT_TRUE(rec.events.back().final);
  // The target was found where the scene put it (arm frame: LIDAR x - 0.10 m).
  ASSERT_TRUE(rec.events.front().has_target);
  EXPECT_NEAR(rec.events.front().target_m.x(), kTargetLidarXM - 0.10, 0.01);
  EXPECT_NEAR(rec.events.front().target_m.y(), 0.0, 0.01);
  // Back at neutral and homed again.
  const ArmSnapshot s = controller_->Snapshot();
  EXPECT_TRUE(s.homed);
  EXPECT_FALSE(s.busy);
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    EXPECT_NEAR(s.feedback.joints_rad[j], model_.neutral_rad[j], 0.05) << JointName(j);
  }
}

TEST_F(GrabControllerTest, WaitsInPlaceForAPlacePosition) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  Recorder rec;
  EXPECT_EQ(controller_->Place({0.2, 0.1, 0}).code(), StatusCode::kFailedPrecondition);
  std::thread placer;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), [&](const GrabEvent& e) {
    rec.Sink()(e);
    PlaceOnRelease(e, {0.2, -0.12});
    if (e.condition == "lifted_waiting_for_place") {
      placer = std::thread([this] {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        EXPECT_EQ(controller_->Place({0.9, 0.0, 0}).code(), StatusCode::kOutOfRange);
        EXPECT_TRUE(controller_->Place({0.2, -0.12, 0}).ok());
      });
    }
  });
  if (placer.joinable()) placer.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kSucceeded) << r->message;
  const std::vector<std::string> c = rec.Conditions();
  EXPECT_NE(std::find(c.begin(), c.end(), "PLACE:lifted_waiting_for_place"), c.end()) << Join(c);
  EXPECT_NE(std::find(c.begin(), c.end(), "PLACE:place_received"), c.end()) << Join(c);
}

class GrabControllerRefusalTest : public GrabControllerTest,
                                  public ::testing::WithParamInterface<bool> {};

// With the shadow move on too: an unreachable place is refused before the arm moves to look.
TEST_P(GrabControllerRefusalTest, ATargetOutOfReachIsRefusedWithAReasonBeforeAnythingMoves) {
  GrabOptions options = Tolerant();
  options.shadow_move = GetParam();
  MakeController(options);
  HomeArm();
  const int writes = SyncWrites();
  Recorder rec;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::AtPoint({0.9, 0.1, 0.0}), rec.Sink());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kOutOfRange);
  EXPECT_NE(r.status().message().find("target (0.900, 0.100) m:"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("too far"), std::string::npos) << r.status().message();
  EXPECT_TRUE(rec.events.empty());
  EXPECT_EQ(SyncWrites(), writes);
  // An unreachable place is refused the same way.
  r = controller_->Grab(GrabRequest::Nearest(Eigen::Vector3d(0.0, 0.9, 0.0)), rec.Sink());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kOutOfRange);
  EXPECT_NE(r.status().message().find("place (0.000, 0.900) m:"), std::string::npos);
  EXPECT_EQ(SyncWrites(), writes);
}

INSTANTIATE_TEST_SUITE_P(ShadowMove, GrabControllerRefusalTest, ::testing::Bool());

// SUCCEEDED means placed: released 30 mm off the place point is PLACED_OFF_TARGET, and nothing
// standing there (the static scene still has it where it was picked) is DROPPED, each with the
// numbers; both go back to neutral.
TEST_F(GrabControllerTest, APlacementTheScansDoNotConfirmIsNotSucceeded) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  Recorder rec;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(Eigen::Vector3d(0.20, 0.12, 0)),
                                             [&](const GrabEvent& e) {
                                               rec.Sink()(e);
                                               PlaceOnRelease(e, {0.20, 0.12}, {0.0, 0.03});
                                             });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kPlacedOffTarget) << r->message;
  EXPECT_NE(r->message.find("from the place point (0.200, 0.120) m"), std::string::npos)
      << r->message;
  std::vector<std::string> c = rec.Conditions();
  EXPECT_NE(std::find(c.begin(), c.end(), "NEUTRAL:placed_off_target"), c.end()) << Join(c);
  EXPECT_TRUE(controller_->Snapshot().homed);

  placed_.placed = false;  // nothing arrives at the place point this time
  Recorder rec2;
  r = controller_->Grab(GrabRequest::Nearest(Eigen::Vector3d(0.20, 0.12, 0)), rec2.Sink());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kDropped) << r->message;
  EXPECT_NE(r->message.find("nothing upright"), std::string::npos) << r->message;
  c = rec2.Conditions();
  EXPECT_NE(std::find(c.begin(), c.end(), "NEUTRAL:placed_object_missing"), c.end()) << Join(c);
}

TEST_F(GrabControllerTest, GrabBeforeHomeIsAPreconditionFailure) {
  MakeController();
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("not homed"), std::string::npos) << r.status().message();
}

TEST_F(GrabControllerTest, AMissIsRetriedThenReported) {
  MakeController();
  HomeArm();  // no object between the fingers: every close runs to the closed limit
  Recorder rec;
  StatusOr<GrabResult> r = [&] {
    GrabRequest req = GrabRequest::Nearest();
    req.max_grip_attempts = 2;
    return controller_->Grab(req, rec.Sink());
  }();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kMissed) << r->message;
  EXPECT_EQ(r->grip_attempts, 2);
  EXPECT_NE(r->message.find("missed the target on all 2 grip attempts"), std::string::npos)
      << r->message;
  const std::vector<std::string> expected = {"APPROACH:grab_accepted",
                                             "GRIP:at_grasp_pose",
                                             "APPROACH:grip_missed_retry",
                                             "GRIP:at_grasp_pose",
                                             "NEUTRAL:grip_missed_retries_exhausted",
                                             "NEUTRAL:at_neutral"};
  EXPECT_EQ(rec.Conditions(), expected) << Join(rec.Conditions());
  EXPECT_TRUE(controller_->Snapshot().homed);  // a miss is no fault: back at neutral
}

TEST_F(GrabControllerTest, StopMidMotionHaltsAndLeavesTheArmUnhomed) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  Recorder rec;
  std::thread stopper;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), [&](const GrabEvent& e) {
    rec.Sink()(e);
    if (e.condition == "grab_accepted") {
      stopper = std::thread([this] {
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        EXPECT_TRUE(controller_->Stop(StopMode::kHoldPosition).ok());
      });
    }
  });
  if (stopper.joinable()) stopper.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kStopped) << r->message;
  ASSERT_FALSE(rec.events.empty());
  EXPECT_EQ(rec.events.back().condition, "stop_requested");
  EXPECT_EQ(rec.events.back().state, GrabState::kApproach);
  // Holding: the base's goal register is where the base is, and it stays there.
  const ArmSnapshot s = controller_->Snapshot();
  EXPECT_FALSE(s.homed);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const ArmSnapshot later = controller_->Snapshot();
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    EXPECT_NEAR(later.feedback.joints_rad[j], s.feedback.joints_rad[j], 0.02) << JointName(j);
  }
  StatusOr<GrabResult> again = controller_->Grab(GrabRequest::Nearest(), {});
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), StatusCode::kFailedPrecondition);
}

TEST_F(GrabControllerTest, AServoThatStopsAnsweringMidGrabLeadsToFaultAndAHold) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  Recorder rec;
  std::thread cutter;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), [&](const GrabEvent& e) {
    rec.Sink()(e);
    if (e.condition == "grab_accepted") {
      cutter = std::thread([this] {
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        EXPECT_TRUE(emulator_->SetConnected(4, false).ok());
      });
    }
  });
  if (cutter.joinable()) cutter.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kFaulted) << r->message;
  ASSERT_FALSE(rec.events.empty());
  const GrabEvent& last = rec.events.back();
  EXPECT_EQ(last.state, GrabState::kFault);
  EXPECT_EQ(last.condition, "servo_not_answering");
  EXPECT_NE(last.message.find("servo 4"), std::string::npos) << last.message;
  EXPECT_NE(last.message.find("holding position"), std::string::npos) << last.message;
  // The servos still listening hold still: the base's goal is where it was when the fault came
  // (it may have been turning: it comes back to it within a moment), and stays there.
  const int base_goal = TableValue(1, 30, 2);
  int base_now = TableValue(1, 36, 2);
  for (int i = 0; i < 50 && std::abs(base_now - base_goal) > 3; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    base_now = TableValue(1, 36, 2);
  }
  EXPECT_NEAR(base_goal, base_now, 3);
  EXPECT_EQ(TableValue(1, 30, 2), base_goal);
  const ArmSnapshot s = controller_->Snapshot();
  EXPECT_EQ(s.state, GrabState::kFault);
  EXPECT_NE(s.fault_reason.find("servo_not_answering"), std::string::npos);
  EXPECT_FALSE(s.homed);
}

TEST_F(GrabControllerTest, ASecondGrabWhileOneRunsIsRefused) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  std::atomic<bool> refused{false};
  std::string why;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), [&](const GrabEvent& e) {
    if (e.condition != "grab_accepted") return;
    // Another caller (the sink runs on the first grab's thread, so ask from a second one).
    std::thread second([&] {
      StatusOr<GrabResult> r2 = controller_->Grab(GrabRequest::Nearest(), {});
      refused = !r2.ok() && r2.status().code() == StatusCode::kFailedPrecondition;
      if (!r2.ok()) why = r2.status().message();
      StatusOr<GrabResult> h = controller_->Home({});
      refused = refused && !h.ok() && h.status().code() == StatusCode::kFailedPrecondition;
      EXPECT_TRUE(controller_->Stop(StopMode::kHoldPosition).ok());
    });
    second.join();
  });
  EXPECT_TRUE(refused) << why;
  EXPECT_NE(why.find("already running (state APPROACH)"), std::string::npos) << why;
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->outcome, GrabOutcome::kStopped);
}

// A ServoIo whose ReadFeedback waits at a gate until opened, counting the reads and the most
// that ran at once.
class GatedReads final : public ServoIo {
 public:
  explicit GatedReads(ServoIo& io) : io_(io) {}
  Status WriteGoals(const JointVector& goal_rad,
                    const std::array<int, kNumJoints>& moving_speed_units) override {
    return io_.WriteGoals(goal_rad, moving_speed_units);
  }
  StatusOr<dynamixel::ArmFeedback> ReadFeedback() override {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ++reads_;
      most_at_once_ = std::max(most_at_once_, ++at_once_);
      cv_.notify_all();
      cv_.wait(lock, [this] { return open_; });
    }
    StatusOr<dynamixel::ArmFeedback> fb = io_.ReadFeedback();
    std::lock_guard<std::mutex> lock(mutex_);
    --at_once_;
    return fb;
  }
  Status SetTorqueEnabled(bool enabled) override { return io_.SetTorqueEnabled(enabled); }

  void WaitForReads(int n) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return reads_ >= n; });
  }
  void Open() {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = true;
    cv_.notify_all();
  }
  int reads() {
    std::lock_guard<std::mutex> lock(mutex_);
    return reads_;
  }
  int most_at_once() {
    std::lock_guard<std::mutex> lock(mutex_);
    return most_at_once_;
  }

 private:
  ServoIo& io_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool open_ = false;
  int reads_ = 0, at_once_ = 0, most_at_once_ = 0;
};

TEST_F(GrabControllerTest, IdleSnapshotsAtOnceShareOneServoRead) {
  // What N WatchState streams do: every one calls Snapshot at its own rate. Those that arrive
  // while a read runs take its result instead of queueing reads of their own on the bus.
  GatedReads gated(*io_);
  StatusOr<std::unique_ptr<GrabController>> c =
      GrabController::Create(model_, gated, scans_.get(), clock_, Tolerant());
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  constexpr int kCallers = 8;
  std::vector<ArmSnapshot> got(kCallers);
  std::vector<std::thread> callers;
  callers.emplace_back([&] { got[0] = (*c)->Snapshot(); });
  gated.WaitForReads(1);  // the first read is at the gate
  for (int i = 1; i < kCallers; ++i) {
    callers.emplace_back([&, i] { got[static_cast<std::size_t>(i)] = (*c)->Snapshot(); });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the others arrive meanwhile
  gated.Open();
  for (auto& t : callers) t.join();
  EXPECT_EQ(gated.most_at_once(), 1);
  EXPECT_LT(gated.reads(), kCallers) << "every caller read the servos itself";
  for (const ArmSnapshot& s : got) {
    EXPECT_TRUE(s.has_feedback);
    EXPECT_EQ(s.feedback.servos.size(), got[0].feedback.servos.size());
  }
}

TEST_F(GrabControllerTest, ATargetThatMovesDuringTheApproachIsTrackedAndReplanned) {
  lidar_.reset();
  lidar_emulator_.reset();
  StartLidar(/*moved_x_m=*/0.03);
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  Recorder rec;
  // The cylinder is pushed 3 cm away as soon as the grab has picked it.
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(Eigen::Vector3d(0.2, 0.12, 0)),
                                             [&](const GrabEvent& e) {
                                               rec.Sink()(e);
                                               if (e.condition == "grab_accepted")
                                                 target_moved_ = true;
                                               PlaceOnRelease(e, {0.20, 0.12});
                                             });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, GrabOutcome::kSucceeded) << r->message << "\n" << Join(rec.Conditions());
  EXPECT_GE(r->replans, 1);
  const std::vector<std::string> c = rec.Conditions();
  EXPECT_NE(std::find(c.begin(), c.end(), "APPROACH:target_moved"), c.end()) << Join(c);
  // The grasp happened at the new position.
  for (const GrabEvent& e : rec.events) {
    if (e.condition == "at_grasp_pose") {
      EXPECT_NEAR(e.target_m.x(), kTargetLidarXM + 0.03 - 0.10, 0.01);
    }
  }
}

GripRequest Action(GripAction action) {
  GripRequest r;
  r.action = action;
  return r;
}

// The gripper alone (Grip): no Home needed; a close on an object holds it; a Grab asked for
// while it runs is refused naming it; with the torque off it is refused until Home.
TEST_F(GrabControllerTest, TheGripperAloneHoldsAnObjectAndExcludesAGrabWhileItRuns) {
  MakeController();
  StatusOr<GripResult> open = controller_->OperateGripper(Action(GripAction::kOpen), {});
  ASSERT_TRUE(open.ok()) << open.status().ToString();
  EXPECT_EQ(open->outcome, GripOutcome::kOpened) << open->message;
  ObjectOfTargetWidth();
  std::vector<GripSample> samples;
  std::string grab_refusal;
  StatusOr<GripResult> held =
      controller_->OperateGripper(Action(GripAction::kClose), [&](const GripSample& s) {
        samples.push_back(s);
        if (samples.size() != 2) return;
        std::thread other([&] {  // another caller, as from another RPC
          StatusOr<GrabResult> g = controller_->Grab(GrabRequest::Nearest(), {});
          grab_refusal = g.ok() ? "not refused" : g.status().ToString();
        });
        other.join();
      });
  ASSERT_TRUE(held.ok()) << held.status().ToString();
  EXPECT_EQ(held->outcome, GripOutcome::kHolding) << held->message;
  EXPECT_GE(held->load_toward_goal, controller_->options().executor.gripper_load_threshold);
  EXPECT_EQ(held->load_threshold, controller_->options().executor.gripper_load_threshold);
  EXPECT_NE(grab_refusal.find("FAILED_PRECONDITION"), std::string::npos) << grab_refusal;
  EXPECT_NE(grab_refusal.find("a grip close"), std::string::npos) << grab_refusal;
  ASSERT_GE(samples.size(), 3u);
  EXPECT_GT(samples.front().gripper_rad, held->gripper_rad);  // closing
  EXPECT_EQ(samples.back().load_toward_goal, held->load_toward_goal);

  ASSERT_TRUE(controller_->Stop(StopMode::kDisableTorque).ok());
  StatusOr<GripResult> limp = controller_->OperateGripper(Action(GripAction::kOpen), {});
  ASSERT_FALSE(limp.ok());
  EXPECT_EQ(limp.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(limp.status().message().find("torque is off"), std::string::npos);
  // The jaws hold the object, and the arm stands where nothing can be put down: Home carries it
  // to neutral with the jaws closed rather than open them in the air.
  Recorder home;
  StatusOr<GrabResult> homed = controller_->Home(home.Sink());
  ASSERT_TRUE(homed.ok()) << homed.status().ToString();
  EXPECT_EQ(homed->outcome, GrabOutcome::kSucceeded) << homed->message;
  const std::vector<std::string> c = home.Conditions();
  EXPECT_NE(std::find(c.begin(), c.end(), "NEUTRAL:home_carrying_object"), c.end()) << Join(c);
  EXPECT_NEAR(
      controller_->Snapshot().feedback.joints_rad[static_cast<std::size_t>(Joint::kGripper)],
      held->hold_rad, 0.05)
      << "the jaws stayed closed on the object";
  StatusOr<GrabResult> refused = controller_->Grab(GrabRequest::Nearest(), {});
  ASSERT_FALSE(refused.ok()) << "a grab would open the jaws on the held object";
  EXPECT_EQ(refused.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find("jaws hold an object"), std::string::npos)
      << refused.status().message();
  open = controller_->OperateGripper(Action(GripAction::kOpen), {});
  ASSERT_TRUE(open.ok()) << open.status().ToString();
  EXPECT_EQ(open->outcome, GripOutcome::kOpened) << open->message;
}

TEST_F(GrabControllerTest, GripRefusesAThresholdOrAnOpeningOutOfRange) {
  MakeController();
  GripRequest bad;
  bad.load_threshold = 1024;
  StatusOr<GripResult> r = controller_->OperateGripper(bad, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  bad = Action(GripAction::kOpen);
  bad.open_gripper_rad = 2.0;
  r = controller_->OperateGripper(bad, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
}

TEST_F(GrabControllerTest, HomeWithAnObjectInTheJawsPutsItDownWhereItIsFirst) {
  MakeController();
  HomeArm();
  ObjectOfTargetWidth();
  // A grab with no place position waits in PLACE holding the object up; Stop ends it there.
  std::thread stopper;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), [&](const GrabEvent& e) {
    if (e.condition == "lifted_waiting_for_place") {
      stopper =
          std::thread([this] { EXPECT_TRUE(controller_->Stop(StopMode::kHoldPosition).ok()); });
    }
  });
  if (stopper.joinable()) stopper.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->outcome, GrabOutcome::kStopped) << r->message;
  Recorder home;
  const kinematics::ArmKinematics kinematics(model_);
  StatusOr<GrabResult> homed = controller_->Home([&](const GrabEvent& e) {
    home.Sink()(e);
    // The emulated cylinder stands where the jaws let it go.
    const JointVector& q = e.joints_rad;
    const Eigen::Vector3d jaws_m = kinematics.GripperCenter(
        {q[0], q[1], q[2], q[3]}, model_.GripperReachFromGripperAngle(q[4]));
    PlaceOnRelease(e, jaws_m.head<2>());
  });
  ASSERT_TRUE(homed.ok()) << homed.status().ToString();
  EXPECT_EQ(homed->outcome, GrabOutcome::kSucceeded) << homed->message;
  EXPECT_NE(homed->message.find("put the held object"), std::string::npos) << homed->message;
  const std::vector<std::string> expected = {"PLACE:home_holding_object",
                                             "RELEASE:at_place_position", "NEUTRAL:released",
                                             "NEUTRAL:placed_upright", "NEUTRAL:at_neutral"};
  EXPECT_EQ(home.Conditions(), expected) << Join(home.Conditions());
  // Let go and back at neutral: the next Home is a plain one.
  Recorder again;
  ASSERT_TRUE(controller_->Home(again.Sink()).ok());
  EXPECT_EQ(again.Conditions().front(), "NEUTRAL:home_requested") << Join(again.Conditions());
}

}  // namespace
}  // namespace armplan::grab
