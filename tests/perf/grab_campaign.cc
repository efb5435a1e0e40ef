// Grab campaign in the MuJoCo twin (issue 8): the real GrabController, executor, perception and
// planner in lockstep with the twin, faster than real time, fixed seed. Each trial builds a
// fresh twin with a random cylinder in reach (some with clutter, some carried at a slow speed),
// homes, grabs the nearest cylinder, places it, and judges the result by the twin's ground truth.
//
//   build/tests/perf/armplan_bench_grab_campaign [--quick] --metrics_out=FILE
//
// Lockstep: a ManualClock whose advance hook steps the twin; servo I/O goes straight to
// Twin::SetServoCommand / ServoState, and scans straight from Twin::CastScan. The bus and the
// LIDAR driver between them are covered by the pty tests (tests/integration/test_grab_sim.py).
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>

#include "drivers/twin/twin.h"
#include "planner/model/arm_config.h"
#include "planner/model/servo_map.h"
#include "server/grab/clock.h"
#include "server/grab/grab_controller.h"
#include "tests/perf/bench_metrics.h"

namespace {

using namespace armplan;
using Wall = std::chrono::steady_clock;

double WallS() { return std::chrono::duration<double>(Wall::now().time_since_epoch()).count(); }

// The servos as the executor sees them, in the twin's control tables.
class TwinServoIo final : public grab::ServoIo {
 public:
  TwinServoIo(const ArmModel& model, twin::Twin& twin) : model_(model), twin_(twin) {
    for (const JointSpec& j : model_.joints) {
      for (const ServoSpec& s : j.servos) {
        dynamixel::PlantCommand c;
        c.torque_enabled = true;  // the arm held at neutral when the trial starts
        c.goal_position_ticks = static_cast<int>(std::lround(
            twin_.ServoState(s.id).ok() ? twin_.ServoState(s.id)->position_ticks : 512));
        commands_[s.id] = c;
        (void)twin_.SetServoCommand(s.id, c);
      }
    }
  }
  Status WriteGoals(const JointVector& goal_rad,
                    const std::array<int, kNumJoints>& speeds) override {
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      for (const ServoSpec& s : model_.joints[j].servos) {
        dynamixel::PlantCommand& c = commands_[s.id];
        c.goal_position_ticks = static_cast<int>(std::clamp<long>(
            std::lround(JointToTicksExact(model_.servo, s, goal_rad[j])), model_.servo.min_ticks,
            model_.servo.max_ticks));
        c.moving_speed = speeds[j];
        if (Status st = twin_.SetServoCommand(s.id, c); !st.ok()) return st;
      }
    }
    return OkStatus();
  }
  StatusOr<dynamixel::ArmFeedback> ReadFeedback() override {
    dynamixel::ArmFeedback fb;
    const double units_per_tick_s =
        model_.servo.rad_per_tick() * 60.0 / (2 * std::numbers::pi) / 0.111;
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      double first = 0;
      for (std::size_t k = 0; k < model_.joints[j].servos.size(); ++k) {
        const ServoSpec& s = model_.joints[j].servos[k];
        StatusOr<dynamixel::PlantState> p = twin_.ServoState(s.id);
        if (!p.ok()) return p.status();
        dynamixel::ServoFeedback f;
        f.id = s.id;
        f.position_ticks = static_cast<int>(std::lround(p->position_ticks));
        f.speed = static_cast<int>(std::lround(p->speed_ticks_per_s * units_per_tick_s));
        f.load = static_cast<int>(std::lround(p->load_fraction * 1023));
        const double rad = TicksToJoint(model_.servo, s, f.position_ticks);
        if (k == 0) {
          first = rad;
          fb.joints_rad[j] = rad;
        } else {
          fb.max_pair_mismatch_rad = std::max(fb.max_pair_mismatch_rad, std::abs(rad - first));
        }
        fb.servos.push_back(f);
        if (trace_ && s.id == model_.joints[kNumJoints - 1].servos.front().id) {
          std::fprintf(stderr, "    t=%.3f gripper goal %d at %d load %d | z %.4f grasped %d\n",
                       twin_.time_s(), commands_[s.id].goal_position_ticks, f.position_ticks,
                       f.load, twin_.Objects()[0].position_m.z(), twin_.Objects()[0].grasped);
        }
      }
    }
    return fb;
  }
  Status SetTorqueEnabled(bool enabled) override {
    for (auto& [id, c] : commands_) {
      c.torque_enabled = enabled;
      if (Status s = twin_.SetServoCommand(id, c); !s.ok()) return s;
    }
    return OkStatus();
  }

 private:
  const ArmModel& model_;
  twin::Twin& twin_;
  std::map<int, dynamixel::PlantCommand> commands_;
  bool trace_ = std::getenv("ARMPLAN_CAMPAIGN_TRACE") != nullptr;
};

// One scan per call, cast in the twin now, converted like UrgDriver does.
class TwinScans final : public grab::ScanSource {
 public:
  TwinScans(twin::Twin& twin, grab::Clock& clock) : twin_(twin), clock_(clock) {}
  StatusOr<perception::LaserScan> NextScan() override {
    // A scan takes 25 ms of the sensor's time.
    clock_.SleepUntil(clock_.NowS() + 0.025);
    std::vector<std::uint32_t> raw;
    twin_.CastScan(sensor_, &raw);
    perception::LaserScan scan;
    const double step = 2 * std::numbers::pi / sensor_.ares;
    scan.angle_increment_rad = step;
    scan.angle_min_rad = (sensor_.amin - sensor_.afrt) * step;
    scan.angle_max_rad = scan.angle_min_rad + (static_cast<double>(raw.size()) - 1) * step;
    scan.range_min_m = sensor_.dmin_mm / 1000.0;
    scan.range_max_m = sensor_.dmax_mm / 1000.0;
    scan.scan_time_s = 0.025;
    scan.ranges_m.resize(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      scan.ranges_m[i] = raw[i] < static_cast<std::uint32_t>(sensor_.dmin_mm)
                             ? std::numeric_limits<double>::quiet_NaN()
                             : raw[i] / 1000.0;
    }
    scan.stamp_s = clock_.NowS();
    return scan;
  }

 private:
  twin::Twin& twin_;
  grab::Clock& clock_;
  hokuyo::SensorParameters sensor_;
};

struct Trial {
  bool moving = false;
  bool clutter = false;
  double x_m = 0, y_m = 0;  // arm base frame
  double vx = 0, vy = 0;    // [m/s]
  double place_x_m = 0, place_y_m = 0;
};

struct Outcome {
  bool success = false, tipped = false;
  // The twin's events on the target (cylinder0): pushed, tipped or hit by an arm geom before
  // the grab's GRIP began (or with no GRIP at all); pushed or tipped after RELEASE ended.
  bool touched_before_grip = false, pushed_after_release = false;
  std::string outcome;  // the grab's, e.g. "SUCCEEDED", "DROPPED"
  std::string events;   // the target's twin events, for the failure lines
  double cycle_s = 0, motion_s = 0, compute_s = 0;
  std::string why;
};

Outcome RunTrial(const ArmModel& model, const Trial& t, unsigned seed) {
  Outcome out;
  hokuyo::SceneFile scene;
  scene.noise.sigma_m = 0.005;
  scene.noise.seed = seed;
  const double lx = -model.lidar_mount.x_m, ly = -model.lidar_mount.y_m;  // arm -> LIDAR frame
  scene.scene.cylinders.push_back({t.x_m + lx, t.y_m + ly, 0.015});
  hokuyo::ObjectPhysics p = hokuyo::kDefaultCylinderPhysics;
  p.velocity_x_m_per_s = t.vx;
  p.velocity_y_m_per_s = t.vy;
  scene.cylinder_physics.push_back(p);
  if (t.clutter) {
    // A wide static post behind the target and off to its side: in the scan, not in the way.
    const double a = std::atan2(t.y_m, t.x_m) + (t.y_m > 0 ? -0.5 : 0.5);
    scene.scene.cylinders.push_back({0.42 * std::cos(a) + lx, 0.42 * std::sin(a) + ly, 0.04});
    hokuyo::ObjectPhysics post = hokuyo::kDefaultCylinderPhysics;
    post.is_static = true;
    scene.cylinder_physics.push_back(post);
  }
  scene.scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
  auto created = twin::Twin::Create(model, scene, {});
  if (!created.ok()) {
    out.why = created.status().ToString();
    return out;
  }
  twin::Twin& tw = **created;
  grab::ManualClock clock(0);
  double stepping_s = 0;
  clock.SetOnAdvance([&](double, double to_s) {
    const double w0 = WallS();
    tw.AdvanceTo(to_s);
    stepping_s += WallS() - w0;
  });
  TwinServoIo io(model, tw);
  TwinScans scans(tw, clock);
  auto controller = grab::GrabController::Create(model, io, &scans, clock, {});
  if (!controller.ok()) {
    out.why = controller.status().ToString();
    return out;
  }
  auto home = (*controller)->Home({});
  if (!home.ok() || home->outcome != grab::GrabOutcome::kSucceeded) {
    out.why = "home: " + (home.ok() ? home->message : home.status().ToString());
    return out;
  }
  const double t0 = clock.NowS(), w0 = WallS(), step0 = stepping_s;
  double grip_s = -1, released_s = -1;  // simulated time the grab entered GRIP, left RELEASE
  auto r = (*controller)->Grab(
      grab::GrabRequest::Nearest(Eigen::Vector3d(t.place_x_m, t.place_y_m, 0)),
      [&](const grab::GrabEvent& e) {
        if (e.state == grab::GrabState::kGrip && grip_s < 0) grip_s = e.time_s;
        if (e.previous == grab::GrabState::kRelease && released_s < 0) released_s = e.time_s;
      });
  out.cycle_s = clock.NowS() - t0;
  out.compute_s = (WallS() - w0) - (stepping_s - step0);
  out.motion_s = out.cycle_s;
  tw.Step(1.0);  // let it come to rest
  const twin::ObjectState o = tw.Objects()[0];
  out.tipped = o.tipped;
  for (const twin::TwinEvent& e : tw.DrainEvents()) {
    const bool on_target = e.object == o.name || (e.kind == twin::EventKind::kCollision &&
                                                  e.detail.find(o.name) != std::string::npos);
    if (!on_target) continue;
    const bool contact = e.kind == twin::EventKind::kPushed ||
                         e.kind == twin::EventKind::kTipped ||
                         e.kind == twin::EventKind::kCollision;
    if (contact && (grip_s < 0 || e.time_s < grip_s)) out.touched_before_grip = true;
    if ((e.kind == twin::EventKind::kPushed || e.kind == twin::EventKind::kTipped) &&
        released_s >= 0 && e.time_s >= released_s) {
      out.pushed_after_release = true;
    }
    char line[240];
    std::snprintf(line, sizeof line, " [t=%.2f %s %s]", e.time_s, twin::EventKindName(e.kind),
                  e.detail.c_str());
    out.events += line;
  }
  if (r.ok()) out.outcome = grab::GrabOutcomeName(r->outcome);
  if (!r.ok()) {
    out.why = "refused: " + r.status().ToString();
    return out;
  }
  const double err = std::hypot(o.position_m.x() - t.place_x_m, o.position_m.y() - t.place_y_m);
  out.success = r->outcome == grab::GrabOutcome::kSucceeded && err < 0.025 && o.tilt_rad < 0.1 &&
                !o.tipped && !o.grasped;
  if (!out.success && std::getenv("ARMPLAN_CAMPAIGN_EVENTS")) {
    std::fprintf(stderr, "  target events (GRIP at %.2f s, released at %.2f s):%s\n", grip_s,
                 released_s, out.events.c_str());
  }
  if (!out.success) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s: %s; placed %.3f m off, tilt %.2f rad",
                  grab::GrabOutcomeName(r->outcome), r->message.c_str(), err, o.tilt_rad);
    out.why = buf;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  return armplan::bench::Main(argc, argv, [] {
    auto model = LoadArmModel(std::string(ARMPLAN_SOURCE_DIR) + "/config/crustcrawler_ax18a.yaml");
    if (!model.ok()) {
      std::fprintf(stderr, "%s\n", model.status().ToString().c_str());
      return;
    }
    const int n_static = bench::Quick() ? 20 : 200, n_moving = bench::Quick() ? 5 : 50;
    std::mt19937 rng(20261213);
    std::uniform_real_distribution<double> radius(0.17, 0.26), side(0.35, 1.1), u(0, 1);
    std::vector<Trial> trials;
    for (int i = 0; i < n_static + n_moving; ++i) {
      Trial t;
      t.moving = i >= n_static;
      t.clutter = u(rng) < 0.3;
      const double r = radius(rng), a = (u(rng) < 0.5 ? -1 : 1) * side(rng);
      t.x_m = r * std::cos(a);
      t.y_m = r * std::sin(a);
      t.place_x_m = r * std::cos(-a);  // the mirror image across the arm's axis
      t.place_y_m = r * std::sin(-a);
      if (t.moving) {  // 5 mm/s along the circle of its reach
        t.vx = -0.005 * std::sin(a);
        t.vy = 0.005 * std::cos(a);
      }
      trials.push_back(t);
    }
    std::vector<double> cycles;
    int ok_static = 0, ok_moving = 0, tipped = 0, touched = 0, pushed_after = 0;
    int succeeded_but_failed = 0;  // the grab said SUCCEEDED, the twin's truth says otherwise
    std::map<std::string, int> outcomes;
    double compute_s = 0, motion_s = 0;
    std::map<std::string, int> failures;
    for (std::size_t i = 0; i < trials.size(); ++i) {
      const Outcome o = RunTrial(*model, trials[i], static_cast<unsigned>(i + 1));
      (trials[i].moving ? ok_moving : ok_static) += o.success ? 1 : 0;
      tipped += o.tipped ? 1 : 0;
      touched += o.touched_before_grip ? 1 : 0;
      pushed_after += o.pushed_after_release ? 1 : 0;
      ++outcomes[o.outcome.empty() ? "REFUSED" : o.outcome];
      succeeded_but_failed += o.outcome == "SUCCEEDED" && !o.success ? 1 : 0;
      compute_s += o.compute_s;
      motion_s += o.motion_s;
      if (o.success) cycles.push_back(o.cycle_s);
      if (o.success && (o.touched_before_grip || o.pushed_after_release)) {
        std::fprintf(stderr, "trial %zu (%s, (%.3f, %.3f)%s): succeeded, but the target was %s:%s\n",
                     i, trials[i].moving ? "moving" : "static", trials[i].x_m, trials[i].y_m,
                     trials[i].clutter ? ", clutter" : "",
                     o.touched_before_grip ? "touched before the grip" : "pushed after the release",
                     o.events.c_str());
      }
      if (!o.success) {
        ++failures[o.why.substr(0, 60)];
        std::fprintf(stderr, "trial %zu (%s, r %.3f, (%.3f, %.3f)%s): %s\n", i,
                     trials[i].moving ? "moving" : "static", std::hypot(trials[i].x_m, trials[i].y_m),
                     trials[i].x_m, trials[i].y_m, trials[i].clutter ? ", clutter" : "",
                     o.why.c_str());
      }
    }
    for (const auto& [why, n] : failures) std::fprintf(stderr, "%4d x %s\n", n, why.c_str());
    for (const auto& [name, n] : outcomes) std::fprintf(stderr, "outcome %s: %d\n", name.c_str(), n);
    bench::Metric("grab.success_rate", static_cast<double>(ok_static) / n_static, "ratio",
                  "static random placements in the twin grabbed and placed upright within 25 mm");
    bench::Metric("grab.moving.success_rate", static_cast<double>(ok_moving) / n_moving, "ratio",
                  "targets carried at 5 mm/s grabbed and placed");
    bench::Metric("grab.tipped_count", tipped, "count", "trials whose cylinder tipped over");
    bench::Metric("grab.target_touched_before_grip", touched, "count",
                  "trials whose target the twin saw pushed, tipped or hit before GRIP began");
    bench::Metric("grab.pushed_after_release", pushed_after, "count",
                  "trials whose placed cylinder the twin saw pushed or tipped after RELEASE");
    bench::Metric("grab.succeeded_not_placed", succeeded_but_failed, "count",
                  "trials the grab reported SUCCEEDED that the twin's truth judges not placed");
    bench::Metric("grab.cycle_s.median", bench::Summarize(cycles).median, "s",
                  "neutral to neutral, simulated time, successful trials");
    bench::Metric("grab.planner_fraction", motion_s > 0 ? compute_s / motion_s : 0, "ratio",
                  "controller wall time outside physics (planning, IK, perception: an upper bound "
                  "on planning) / simulated motion time");
    bench::Metric("grab.campaign_trials", static_cast<double>(trials.size()), "count",
                  "static + moving trials");
  });
}
