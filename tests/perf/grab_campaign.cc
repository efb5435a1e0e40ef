// Grab campaign in the MuJoCo twin (issues 8 and 15): the scenes a user meets, in families, each
// with its own fixed seed and counts, LIDAR noise sigma 10 mm and a per-scene range bias drawn
// within +-10 mm, every trial judged by the twin's ground truth (docs/GRAB.md "Grab campaign").
//
//   build/tests/perf/armplan_bench_grab_campaign [--quick] [--family NAME] [--server-log FILE]
//                                               [--trace N] [--metrics_out=FILE]
//
// --trace N (with --family): trial N's timeline on stderr (a lockstep trial): every 20 ms of
// simulated time the target's centre, tilt and the fingers' centres, with the controller's log
// (its transitions among them) and the twin's events where they happen.
//
// Families: thin, wide, clutter, edge, shadow, too_wide (must be refused before any motion),
// moving (5-20 mm/s, across and along the line of sight), nudge (seen farther than it stands; a
// touch slides or tips it) and offcentre (range bias 10-20 mm). Every fifth trial of each family
// runs through the real drivers over the ptys: its own `armplan-server --sim --scene FILE`
// (server_process.h), Home, the gRPC Grab, judged by GetSimTruth. The others run in lockstep: the
// real GrabController, executor, perception and planner on a ManualClock whose advance hook steps
// the twin; servo I/O straight to Twin::SetServoCommand / ServoState and scans straight from
// Twin::CastScan.
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "common/str_format.h"
#include "drivers/twin/twin.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_config.h"
#include "planner/model/servo_map.h"
#include "server/grab/clock.h"
#include "server/grab/grab_controller.h"
#include "server/grab/jaw_fit.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/server_process.h"
#include "tests/server/grab/twin_io.h"

namespace {

using namespace armplan;
namespace v1 = armplan::v1;
using Wall = std::chrono::steady_clock;

double WallS() { return std::chrono::duration<double>(Wall::now().time_since_epoch()).count(); }
constexpr double kDeg = std::numbers::pi / 180;

// The campaign's noise and judgement.
constexpr double kSigmaM = 0.010;           // LIDAR range noise, 1-sigma
constexpr double kMaxBiasM = 0.010;         // per-scene range bias, uniform within +-this
constexpr double kPlaceToleranceM = 0.025;  // placed: within this of the place point ...
constexpr double kUprightRad = 0.1;         // ... and tilted less than this
constexpr double kStillRad = 0.01;          // a refusal: no joint moved more than this
constexpr double kSimSpeed = 2;           // the pty trials (as tests/integration/test_grab_sim.py)
constexpr int kPtyEvery = 5;              // every fifth trial of a family through the ptys
const char* const kTarget = "cylinder0";  // the scene's first cylinder is the target

// ---- Lockstep plumbing (tests/server/grab/twin_io.h) ----

using grab::testing::TwinScans;
using grab::testing::TwinServoIo;

// ---- Scenes ----

struct Post {  // a static tall cylinder (clutter)
  double x_m = 0, y_m = 0, radius_m = 0;
};

struct Scene {
  std::string family, kind;  // kind: the family's variant, e.g. "post_in_the_way"
  int index = 0;             // within the family
  bool pty = false;
  double x_m = 0, y_m = 0, radius_m = 0;  // the target, arm base frame
  double vx = 0, vy = 0;                  // [m/s]
  double speed_mm_s = 0;                  // moving: the family's speed class [mm/s]
  // The target's physics (nudge: low friction slides, light and grippy tips).
  double friction = hokuyo::kDefaultCylinderPhysics.friction;
  double mass_kg = hokuyo::kDefaultCylinderPhysics.mass_kg;
  std::optional<Post> post;
  double place_x_m = 0, place_y_m = 0;
  double bias_m = 0;
  unsigned noise_seed = 1;
  bool graspable = true;  // false: too_wide, a correct refusal is the success

  std::string Describe() const {
    std::string s = StrFormat(
        "%s #%d (%s%s): target (%.4f, %.4f) m r %.1f mm (reach %.3f m, bearing %.1f deg), place "
        "(%.3f, %.3f), bias %+.1f mm, noise seed %u",
        family.c_str(), index, kind.c_str(), pty ? ", pty" : ", lockstep", x_m, y_m,
        1000 * radius_m, std::hypot(x_m, y_m), std::atan2(y_m, x_m) / kDeg, place_x_m, place_y_m,
        1000 * bias_m, noise_seed);
    if (post) {
      s +=
          StrFormat(", post (%.4f, %.4f) m r %.1f mm", post->x_m, post->y_m, 1000 * post->radius_m);
    }
    if (vx != 0 || vy != 0) s += StrFormat(", velocity (%.4f, %.4f) m/s", vx, vy);
    if (friction != hokuyo::kDefaultCylinderPhysics.friction ||
        mass_kg != hokuyo::kDefaultCylinderPhysics.mass_kg) {
      s += StrFormat(", friction %.2f, mass %.3f kg", friction, mass_kg);
    }
    return s;
  }
};

// The scene as the twin and the server's --scene read it (LIDAR frame, docs/LIDAR.md).
hokuyo::SceneFile ToSceneFile(const ArmModel& model, const Scene& s) {
  hokuyo::SceneFile scene;
  scene.noise.sigma_m = kSigmaM;
  scene.noise.bias_m = s.bias_m;
  scene.noise.seed = s.noise_seed;
  const double lx = -model.lidar_mount.x_m, ly = -model.lidar_mount.y_m;  // arm -> LIDAR frame
  scene.scene.cylinders.push_back({s.x_m + lx, s.y_m + ly, s.radius_m});
  hokuyo::ObjectPhysics p = hokuyo::kDefaultCylinderPhysics;
  p.velocity_x_m_per_s = s.vx;
  p.velocity_y_m_per_s = s.vy;
  p.friction = s.friction;
  p.mass_kg = s.mass_kg;
  scene.cylinder_physics.push_back(p);
  if (s.post) {
    scene.scene.cylinders.push_back({s.post->x_m + lx, s.post->y_m + ly, s.post->radius_m});
    hokuyo::ObjectPhysics post = hokuyo::kDefaultCylinderPhysics;
    post.is_static = true;
    scene.cylinder_physics.push_back(post);
  }
  scene.scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
  return scene;
}

std::string ToSceneYaml(const ArmModel& model, const Scene& s) {
  const double lx = -model.lidar_mount.x_m, ly = -model.lidar_mount.y_m;
  std::string y = StrFormat(
      "# grab campaign: %s\nframe: lidar\nnoise: {sigma_m: %.4f, bias_m: %.6f, seed: %u, "
      "max_range_m: 30.0}\ncylinders:\n",
      s.Describe().c_str(), kSigmaM, s.bias_m, s.noise_seed);
  y += StrFormat("  - {x_m: %.6f, y_m: %.6f, radius_m: %.6f", s.x_m + lx, s.y_m + ly, s.radius_m);
  if (s.vx != 0 || s.vy != 0) y += StrFormat(", velocity_m_per_s: [%.6f, %.6f]", s.vx, s.vy);
  y += StrFormat(", friction: %.4f, mass_kg: %.4f", s.friction, s.mass_kg);
  y += "}\n";
  if (s.post) {
    y += StrFormat("  - {x_m: %.6f, y_m: %.6f, radius_m: %.6f, static: true}\n", s.post->x_m + lx,
                   s.post->y_m + ly, s.post->radius_m);
  }
  y += "boxes: []\nwalls:\n  - {x1_m: 2.0, y1_m: -3.0, x2_m: 2.0, y2_m: 3.0}\n";
  return y;
}

// Where scenes may put a cylinder: on the ground outside the vehicle's footprint and the mast
// (collision.chassis and lidar_housing of the arm config, + 10 mm).
bool ClearOfVehicle(const ArmModel& model, double x_m, double y_m, double radius_m) {
  auto clear = [&](const AlignedBoxSpec& b) {
    const double m = radius_m + b.padding_m + 0.01;
    return x_m > b.x_max_m + m || x_m < b.x_min_m - m || y_m > b.y_max_m + m || y_m < b.y_min_m - m;
  };
  if (!model.collision.configured) return true;
  return clear(model.collision.chassis) && clear(model.collision.lidar_housing);
}

// The bearing of an arm-frame point as the LIDAR sees it [rad].
double LidarBearing(const ArmModel& model, double x_m, double y_m) {
  return std::atan2(y_m - model.lidar_mount.y_m, x_m - model.lidar_mount.x_m);
}

struct Geometry {
  const ArmModel& model;
  kinematics::ArmKinematics kin;
  double clearance_m;    // the grab's jaw clearance (GrabOptions)
  double max_level_r_m;  // MaxLevelGraspRadius
  explicit Geometry(const ArmModel& m)
      : model(m),
        kin(m),
        clearance_m(grab::GrabOptions{}.jaw_clearance_m),
        max_level_r_m(MaxLevelGraspRadius(m, grab::GrabOptions{}.jaw_clearance_m)) {}
  // The outer end of the level grasp's reach for a cylinder of this radius on this bearing:
  // the farthest reach the four-vector IK solves [m].
  double OuterLevelReach(double radius_m, double bearing_rad) const {
    const kinematics::FourVectorOptions o{.jaw_opening_m = 2 * radius_m + clearance_m};
    double lo = 0.15, hi = 0.6;
    for (int i = 0; i < 40; ++i) {
      const double mid = 0.5 * (lo + hi);
      const bool ok =
          kin.SolveFourVector(
                 Eigen::Vector2d(mid * std::cos(bearing_rad), mid * std::sin(bearing_rad)), o)
              .ok();
      (ok ? lo : hi) = mid;
    }
    return lo;
  }
};

using Rng = std::mt19937;
double U(Rng& rng, double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }
double Sign(Rng& rng) { return U(rng, 0, 1) < 0.5 ? -1.0 : 1.0; }

void SetPolar(double reach_m, double bearing_rad, double* x, double* y) {
  *x = reach_m * std::cos(bearing_rad);
  *y = reach_m * std::sin(bearing_rad);
}

// The place point: the target's mirror image across the arm's axis, at a middle reach.
void MirrorPlace(Rng& rng, Scene* s) {
  SetPolar(U(rng, 0.18, 0.24), -std::atan2(s->y_m, s->x_m), &s->place_x_m, &s->place_y_m);
}

// A target of radius r at a middle reach, in plain view (20-63 deg off the arm's axis), clear
// of the vehicle.
void PlainViewTarget(const Geometry& g, Rng& rng, double r, Scene* s) {
  do {
    SetPolar(U(rng, 0.16, 0.28), Sign(rng) * U(rng, 20, 63) * kDeg, &s->x_m, &s->y_m);
  } while (!ClearOfVehicle(g.model, s->x_m, s->y_m, r));
  s->radius_m = r;
}

// One scene of a family (the family's rng draws it whole).
Scene MakeScene(const Geometry& g, const std::string& family, int index, Rng& rng) {
  Scene s;
  s.family = family;
  s.index = index;
  s.pty = index % kPtyEvery == kPtyEvery - 1;
  s.bias_m = U(rng, -kMaxBiasM, kMaxBiasM);
  s.noise_seed = static_cast<unsigned>(rng());
  const ArmModel& model = g.model;
  if (family == "thin") {
    s.kind = "radius 10-16 mm";
    PlainViewTarget(g, rng, U(rng, 0.010, 0.016), &s);
    MirrorPlace(rng, &s);
  } else if (family == "wide") {
    s.kind = StrFormat("radius 17-%.1f mm", 1000 * (g.max_level_r_m - 0.002));
    PlainViewTarget(g, rng, U(rng, 0.017, g.max_level_r_m - 0.002), &s);
    MirrorPlace(rng, &s);
  } else if (family == "too_wide") {
    s.kind = StrFormat("radius %.1f-55 mm", 1000 * (g.max_level_r_m + 0.005));
    s.graspable = false;
    PlainViewTarget(g, rng, U(rng, g.max_level_r_m + 0.005, 0.055), &s);
    MirrorPlace(rng, &s);
  } else if (family == "moving") {
    // 5, 10, 15, 20 mm/s in turn; across the line of sight (along its circle, either way) or
    // along it (toward or away from the LIDAR).
    s.speed_mm_s = 5.0 * (1 + index % 4);
    const double v = s.speed_mm_s / 1000;
    const double r = U(rng, 0.17, 0.26), a = Sign(rng) * U(rng, 20, 63) * kDeg;
    SetPolar(r, a, &s.x_m, &s.y_m);
    s.radius_m = 0.015;
    const bool across = (index / 4) % 2 == 0;
    const double sense = Sign(rng);
    Eigen::Vector2d dir(-std::sin(a), std::cos(a));
    if (!across) {
      dir = Eigen::Vector2d(s.x_m - model.lidar_mount.x_m, s.y_m - model.lidar_mount.y_m)
                .normalized();
    }
    s.vx = sense * v * dir.x();
    s.vy = sense * v * dir.y();
    s.kind = StrFormat("%.0f mm/s %s the line of sight (%s)", s.speed_mm_s,
                       across ? "across" : "along",
                       across ? (sense > 0 ? "counter-clockwise" : "clockwise")
                              : (sense > 0 ? "away" : "toward the LIDAR"));
    SetPolar(r, -a, &s.place_x_m, &s.place_y_m);
  } else if (family == "nudge") {
    // A range bias of +10 to +20 mm (the target seen farther than it stands: an open-loop
    // approach runs the palm into it), on a target a touch slides (friction 0.05-0.15) or one
    // light and grippy enough that a push tips it (50 g, friction 1.2).
    const bool slides = index % 2 == 0;
    s.kind = slides ? "low friction, seen 10-20 mm farther" : "light, tips, seen 10-20 mm farther";
    PlainViewTarget(g, rng, U(rng, 0.012, 0.018), &s);
    s.bias_m = U(rng, 0.010, 0.020);
    s.friction = slides ? U(rng, 0.05, 0.15) : 1.2;
    s.mass_kg = slides ? hokuyo::kDefaultCylinderPhysics.mass_kg : 0.05;
    MirrorPlace(rng, &s);
  } else if (family == "offcentre") {
    s.kind = "range bias 10-20 mm either way";
    PlainViewTarget(g, rng, U(rng, 0.012, 0.018), &s);
    s.bias_m = Sign(rng) * U(rng, 0.010, 0.020);
    MirrorPlace(rng, &s);
  } else if (family == "shadow") {
    // On a LIDAR ray within +-8 deg of straight ahead: behind the upper arm at neutral (which
    // hides about +-11 deg), at a middle reach; placed in plain view.
    s.kind = "behind the arm at neutral";
    s.radius_m = U(rng, 0.012, 0.020);
    const double reach = U(rng, 0.17, 0.28), beta = U(rng, -8, 8) * kDeg;
    const double lx = model.lidar_mount.x_m;  // the LIDAR at (lx, 0): |(lx + d cos b, d sin b)|
    const double d =
        -lx * std::cos(beta) + std::sqrt(reach * reach - lx * lx * std::sin(beta) * std::sin(beta));
    s.x_m = lx + d * std::cos(beta);
    s.y_m = d * std::sin(beta);
    SetPolar(U(rng, 0.18, 0.24), Sign(rng) * U(rng, 35, 55) * kDeg, &s.place_x_m, &s.place_y_m);
  } else if (family == "edge") {
    s.radius_m = U(rng, 0.012, 0.020);
    const double pick = U(rng, 0, 1);
    for (;;) {
      const double a = Sign(rng) * U(rng, 20, 55) * kDeg;
      double reach = 0;
      if (pick < 0.4) {
        // The inner end: as near the yaw axis as the vehicle's footprint and the arm's own
        // shadow leave room for.
        s.kind = "inner end";
        reach = U(rng, 0.115, 0.145);
      } else {
        const double outer = g.OuterLevelReach(s.radius_m, a);
        if (pick < 0.8) {
          s.kind = "outer end";
          reach = U(rng, outer - 0.025, outer - 0.001);
        } else {
          // Past the level grasp's reach by a few mm: the gripper must tilt (the refinement).
          s.kind = "past the level reach";
          reach = U(rng, outer + 0.001, outer + 0.005);
        }
      }
      SetPolar(reach, a, &s.x_m, &s.y_m);
      if (ClearOfVehicle(model, s.x_m, s.y_m, s.radius_m) &&
          std::abs(LidarBearing(model, s.x_m, s.y_m)) > 15 * kDeg) {
        break;
      }
    }
    MirrorPlace(rng, &s);
  } else if (family == "clutter") {
    s.radius_m = U(rng, 0.012, 0.020);
    const bool in_the_way = U(rng, 0, 1) < 0.5;
    s.kind = in_the_way ? "post in the way of the transfer" : "post beside the target";
    for (;;) {
      const double reach = U(rng, 0.18, 0.26), a = Sign(rng) * U(rng, 40, 63) * kDeg;
      SetPolar(reach, a, &s.x_m, &s.y_m);
      SetPolar(reach, -a, &s.place_x_m, &s.place_y_m);
      Post p;
      p.radius_m = U(rng, 0.015, 0.030);
      if (in_the_way) {
        // On the arc the transfer sweeps from the target to its mirror image, out of the arm's
        // shadow.
        SetPolar(reach + U(rng, -0.02, 0.02), Sign(rng) * U(rng, 22, 32) * kDeg, &p.x_m, &p.y_m);
      } else {
        // To one side of the approach line, beyond the strip a finger sweeps (CheckJawFit on the
        // truth with the post 8 mm wider: the detection's scatter does not make it too tight).
        const Eigen::Vector2d t(s.x_m, s.y_m), u = t.normalized(), n(-u.y(), u.x());
        const Eigen::Vector2d c = t +
                                  Sign(rng) * (s.radius_m + p.radius_m + U(rng, 0.02, 0.05)) * n +
                                  U(rng, -0.02, 0.02) * u;
        p.x_m = c.x();
        p.y_m = c.y();
        grab::JawFitQuery q{.target_xy_m = t,
                            .radius_m = s.radius_m,
                            .jaw_clearance_m = g.clearance_m,
                            .approach_distance_m = grab::GrabOptions{}.approach_distance_m,
                            .others = {{c, p.radius_m + 0.008}}};
        if (!grab::CheckJawFit(model, q).ok()) continue;
      }
      const double to_target = std::hypot(p.x_m - s.x_m, p.y_m - s.y_m);
      const double to_place = std::hypot(p.x_m - s.place_x_m, p.y_m - s.place_y_m);
      if (to_target < s.radius_m + p.radius_m + 0.02 || to_place < s.radius_m + p.radius_m + 0.06 ||
          !ClearOfVehicle(model, p.x_m, p.y_m, p.radius_m) ||
          !ClearOfVehicle(model, s.x_m, s.y_m, s.radius_m) ||
          std::abs(LidarBearing(model, p.x_m, p.y_m)) < 14 * kDeg ||
          // Farther out than the target by more than the looks' scatter: a nearer post would be
          // the nearest cylinder, which a `nearest` grab rightly takes (it then lifts a post).
          std::hypot(p.x_m, p.y_m) < std::hypot(s.x_m, s.y_m) + 0.01) {
        continue;
      }
      s.post = p;
      break;
    }
  }
  return s;
}

// ---- What a trial saw, from the lockstep twin or from GetSimTruth ----

struct Event {
  double time_s = 0;
  std::string kind, object, detail;
};

struct TrialData {
  bool refused = false;                 // the Grab call itself failed (nothing streamed / status)
  std::string refusal;                  // its status
  std::string outcome;                  // e.g. "SUCCEEDED"
  std::string message;                  // the final event's
  double grip_s = -1, released_s = -1;  // simulated time the grab entered GRIP, left RELEASE
  double cycle_s = 0, compute_s = 0;
  //! Lockstep: the sum of the motions' physical floors (GrabResult::steps), -1 when unknown.
  double floor_s = -1;
  std::vector<grab::CycleStep> steps;  // lockstep: every motion of the grab
  bool have_target = false;
  double target_x_m = 0, target_y_m = 0, tilt_rad = 0;
  bool tipped = false, grasped = false;
  double joints_moved_rad = 0;   // max over the arm joints, before vs after the grab
  // The target's truth at the grab's start and when GRIP began (or at the end without a GRIP):
  // for a static target, how far the arm pushed it before the grip.
  bool have_start = false, have_at_grip = false;
  double start_x_m = 0, start_y_m = 0, grip_x_m = 0, grip_y_m = 0;
  //! Lockstep, when the lift began: the target's axis beyond the fingers' centres along the
  //! jaws (+: toward the tips), and the held object's tilt at the end of the lift [m, rad].
  double grip_depth_m = std::numeric_limits<double>::quiet_NaN(), lift_tilt_rad = 0;
  //! Lockstep: the tool axis' pitch (the truth) when the lift began and when the release began,
  //! and the held object's tilt then [rad]. A clamped tube tilts with the pitch (issue 15).
  double grip_pitch_rad = std::numeric_limits<double>::quiet_NaN(),
         release_pitch_rad = std::numeric_limits<double>::quiet_NaN(), release_tilt_rad = 0;
  std::vector<Event> events;     // the twin's, since Home
  std::vector<std::string> log;  // the grab's transitions, for the failure lines
  std::string error;             // the trial could not run (server did not start, ...)
};

struct Verdict {
  bool success = false, tipped = false, touched_before_grip = false, pushed_after_release = false;
  bool succeeded_not_placed = false, placed = false;
  double place_error_m = -1;  // released upright: distance from the place point
  std::string why;            // for a failure: the grab's outcome/message, the twin's events
  std::string cause;          // a short key to group failures by
};

bool Concerns(const Event& e, const std::string& object) {
  return e.object == object ||
         (e.kind == "collision" && e.detail.find(object) != std::string::npos);
}

std::string EventsText(const std::vector<Event>& events) {
  std::string s;
  for (const Event& e : events) {
    if (e.kind == "grasped" || e.kind == "released") continue;  // the normal grab
    s += StrFormat(" [t=%.2f %s %s %s]", e.time_s, e.kind.c_str(), e.object.c_str(),
                   e.detail.c_str());
  }
  return s;
}

Verdict Judge(const Scene& s, const TrialData& d) {
  Verdict v;
  if (!d.error.empty()) {
    v.why = "trial did not run: " + d.error;
    v.cause = "trial did not run";
    return v;
  }
  bool other_contact = false;
  std::string other;
  for (const Event& e : d.events) {
    const bool on_target = Concerns(e, kTarget);
    const bool contact = e.kind == "pushed" || e.kind == "tipped" || e.kind == "collision";
    if (on_target && contact && (d.grip_s < 0 || e.time_s < d.grip_s)) v.touched_before_grip = true;
    if (on_target && (e.kind == "pushed" || e.kind == "tipped") && d.released_s >= 0 &&
        e.time_s >= d.released_s) {
      v.pushed_after_release = true;
    }
    if (e.kind == "tipped") v.tipped = true;
    if (!on_target && (e.kind == "collision" || e.kind == "pushed" || e.kind == "tipped")) {
      other_contact = true;
      other = e.kind + " " + e.object + " " + e.detail;
    }
  }
  v.tipped = v.tipped || d.tipped;
  const std::string events = EventsText(d.events);
  if (!s.graspable) {
    const bool quiet = std::none_of(d.events.begin(), d.events.end(), [](const Event& e) {
      return e.kind == "pushed" || e.kind == "tipped" || e.kind == "grasped" ||
             e.kind == "collision";
    });
    v.success = d.refused && d.joints_moved_rad < kStillRad && quiet;
    if (!v.success) {
      v.cause = !d.refused ? "not refused: " + d.outcome
                           : (d.joints_moved_rad >= kStillRad ? "refused after moving"
                                                              : "refused, twin events");
      v.why = StrFormat("%s; joints moved %.3f rad; %s%s", v.cause.c_str(), d.joints_moved_rad,
                        d.refused ? d.refusal.c_str() : d.message.c_str(), events.c_str());
    }
    return v;
  }
  if (d.refused) {
    v.cause = "refused: " + d.refusal.substr(0, d.refusal.find(':'));
    v.why = "refused: " + d.refusal + events;
    return v;
  }
  double err = -1;
  if (d.have_target) err = std::hypot(d.target_x_m - s.place_x_m, d.target_y_m - s.place_y_m);
  const bool upright = d.have_target && !d.tipped && d.tilt_rad < kUprightRad && !d.grasped;
  if (d.released_s >= 0 && upright) v.place_error_m = err;
  v.placed = upright && err >= 0 && err < kPlaceToleranceM;
  v.success = d.outcome == "SUCCEEDED" && v.placed && !v.touched_before_grip && !other_contact;
  v.succeeded_not_placed = d.outcome == "SUCCEEDED" && !v.placed;
  if (!v.success) {
    if (d.outcome != "SUCCEEDED") {
      v.cause = d.outcome;
    } else if (!v.placed) {
      v.cause = "SUCCEEDED but not placed (twin)";
    } else if (v.touched_before_grip) {
      v.cause = "SUCCEEDED but the target was touched before GRIP";
    } else {
      v.cause = "SUCCEEDED but the arm touched something else";
    }
    if (v.tipped) v.cause += ", tipped";
    v.why = StrFormat(
        "%s: %s; GRIP at %.2f s, RELEASE left at %.2f s (simulated); target now "
        "%.3f m from the place, tilt %.2f rad%s%s%s",
        d.outcome.c_str(), d.message.c_str(), d.grip_s, d.released_s, err, d.tilt_rad,
        d.grasped ? ", still grasped" : "",
        other_contact ? (", other contact: " + other).c_str() : "", events.c_str());
  }
  return v;
}

double MaxJointDelta(const JointVector& a, const JointVector& b) {
  double m = 0;
  for (std::size_t j = 0; j < kNumArmJoints; ++j) m = std::max(m, std::abs(a[j] - b[j]));
  return m;
}

int g_trace_trial = -1;  // --trace N
bool g_trace_now = false;  // the trial running is the traced one

// The gripper's pitch (the truth): its tool axis' (the body z axis: the wrist roll axis, along
// which the finger pivots sit) angle above the horizontal [rad]; NaN without the body. Not the
// body x axis: that is the jaws' closing axis, level whenever the fingers close side by side,
// whatever the pitch (a held tube tilts with the tool axis: issue 15's lean).
double ToolPitch(twin::Twin& tw) {
  StatusOr<Eigen::Isometry3d> g = tw.BodyPose("gripper");
  if (!g.ok()) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d z = g->linear().col(2);
  return std::atan2(z.z(), z.head<2>().norm());
}

// One line of --trace: the target and the fingers at the twin's time.
void TraceLine(twin::Twin& tw) {
  std::string line = StrFormat("t=%.2f", tw.time_s());
  for (const twin::ObjectState& o : tw.Objects()) {
    if (o.name != kTarget) continue;
    line += StrFormat(" target (%.4f, %.4f, %.4f) tilt %.3f%s", o.position_m.x(), o.position_m.y(),
                      o.position_m.z(), o.tilt_rad, o.grasped ? " grasped" : "");
  }
  for (const char* site : {"finger_left_center", "finger_right_center"}) {
    StatusOr<Eigen::Vector3d> p = tw.SitePosition(site);
    if (p.ok()) line += StrFormat(" %s (%.4f, %.4f, %.4f)", site, p->x(), p->y(), p->z());
  }
  line += StrFormat(" gripper pitch %.3f", ToolPitch(tw));
  std::fprintf(stderr, "  trace %s\n", line.c_str());
}

TrialData RunLockstep(const ArmModel& model, const Scene& s) {
  TrialData d;
  auto created = twin::Twin::Create(model, ToSceneFile(model, s), {});
  if (!created.ok()) {
    d.error = created.status().ToString();
    return d;
  }
  twin::Twin& tw = **created;
  grab::ManualClock clock(0);
  double stepping_s = 0;
  bool tracing = false;  // from the grab's start
  double next_trace_s = 0;
  std::vector<twin::TwinEvent> traced_events;
  clock.SetOnAdvance([&](double, double to_s) {
    const double w0 = WallS();
    if (!tracing) {
      tw.AdvanceTo(to_s);
    } else {
      while (tw.time_s() < to_s - 1e-9) {
        tw.AdvanceTo(std::min(to_s, next_trace_s));
        const std::vector<twin::TwinEvent> now = tw.DrainEvents();
        for (const twin::TwinEvent& e : now) {
          std::fprintf(stderr, "  trace t=%.3f event %s %s %s\n", e.time_s,
                       twin::EventKindName(e.kind), e.object.c_str(), e.detail.c_str());
        }
        traced_events.insert(traced_events.end(), now.begin(), now.end());
        if (tw.time_s() >= next_trace_s - 1e-9) {
          TraceLine(tw);
          next_trace_s += 0.02;
        }
      }
    }
    stepping_s += WallS() - w0;
  });
  TwinServoIo io(model, tw);
  TwinScans scans(tw, clock);
  auto controller = grab::GrabController::Create(model, io, &scans, clock, {});
  if (!controller.ok()) {
    d.error = controller.status().ToString();
    return d;
  }
  (*controller)->SetLogger([&d, &clock, &tracing](const std::string& line) {
    if (tracing) std::fprintf(stderr, "  trace t=%.3f log %s\n", clock.NowS(), line.c_str());
    d.log.push_back(line);
  });
  auto home = (*controller)->Home({});
  if (!home.ok() || home->outcome != grab::GrabOutcome::kSucceeded) {
    d.error = "home: " + (home.ok() ? home->message : home.status().ToString());
    return d;
  }
  clock.SleepUntil(clock.NowS() + 1.0);  // Home settles within 0.06 rad: let the arm come to rest
  d.log.clear();
  std::vector<twin::TwinEvent> events = tw.DrainEvents();  // Home's, if any, are kept
  StatusOr<dynamixel::ArmFeedback> before = io.ReadFeedback();
  const auto target_xy = [&tw](double* x, double* y) {
    for (const twin::ObjectState& o : tw.Objects()) {
      if (o.name != kTarget) continue;
      *x = o.position_m.x();
      *y = o.position_m.y();
      return true;
    }
    return false;
  };
  d.have_start = target_xy(&d.start_x_m, &d.start_y_m);
  const double t0 = clock.NowS(), w0 = WallS(), step0 = stepping_s;
  tracing = g_trace_now;
  next_trace_s = clock.NowS();
  auto r = (*controller)
               ->Grab(grab::GrabRequest::Nearest(Eigen::Vector3d(s.place_x_m, s.place_y_m, 0)),
                      [&](const grab::GrabEvent& e) {
                        if (e.state == grab::GrabState::kGrip && d.grip_s < 0) {
                          d.grip_s = e.time_s;
                          d.have_at_grip = target_xy(&d.grip_x_m, &d.grip_y_m);
                        }
                        if (e.previous == grab::GrabState::kRelease && d.released_s < 0)
                          d.released_s = e.time_s;
                        if (e.state == grab::GrabState::kLift && std::isnan(d.grip_depth_m)) {
                          StatusOr<Eigen::Vector3d> l = tw.SitePosition("finger_left_center");
                          StatusOr<Eigen::Vector3d> r = tw.SitePosition("finger_right_center");
                          double x = 0, y = 0;
                          if (l.ok() && r.ok() && target_xy(&x, &y)) {
                            const Eigen::Vector2d mid = 0.5 * (l->head<2>() + r->head<2>());
                            d.grip_depth_m = (Eigen::Vector2d(x, y) - mid).dot(mid.normalized());
                          }
                        }
                        if (e.state == grab::GrabState::kLift && std::isnan(d.grip_pitch_rad))
                          d.grip_pitch_rad = ToolPitch(tw);
                        if (e.state == grab::GrabState::kRelease &&
                            std::isnan(d.release_pitch_rad)) {
                          d.release_pitch_rad = ToolPitch(tw);
                          for (const twin::ObjectState& o : tw.Objects())
                            if (o.name == kTarget) d.release_tilt_rad = o.tilt_rad;
                        }
                        if (e.previous == grab::GrabState::kLift) {
                          for (const twin::ObjectState& o : tw.Objects())
                            if (o.name == kTarget) d.lift_tilt_rad = o.tilt_rad;
                        }
                      });
  d.cycle_s = clock.NowS() - t0;
  d.compute_s = (WallS() - w0) - (stepping_s - step0);
  tw.Step(1.0);  // let it come to rest
  StatusOr<dynamixel::ArmFeedback> after = io.ReadFeedback();
  if (before.ok() && after.ok())
    d.joints_moved_rad = MaxJointDelta(before->joints_rad, after->joints_rad);
  for (const twin::ObjectState& o : tw.Objects()) {
    if (o.name != kTarget) continue;
    d.have_target = true;
    d.target_x_m = o.position_m.x();
    d.target_y_m = o.position_m.y();
    d.tilt_rad = o.tilt_rad;
    d.tipped = o.tipped;
    d.grasped = o.grasped;
  }
  if (!d.have_at_grip && d.have_target) {
    d.have_at_grip = true;
    d.grip_x_m = d.target_x_m;
    d.grip_y_m = d.target_y_m;
  }
  events.insert(events.end(), traced_events.begin(), traced_events.end());
  for (const twin::TwinEvent& e : tw.DrainEvents()) events.push_back(e);
  d.events.reserve(events.size());
  for (const twin::TwinEvent& e : events) {
    d.events.push_back({e.time_s, twin::EventKindName(e.kind), e.object, e.detail});
  }
  if (!r.ok()) {
    d.refused = true;
    d.refusal = r.status().ToString();
    return d;
  }
  d.outcome = grab::GrabOutcomeName(r->outcome);
  d.message = r->message;
  d.steps = r->steps;
  d.floor_s = 0;
  for (const grab::CycleStep& step : r->steps) d.floor_s += step.floor_s;
  return d;
}

// Where a cycle's time goes: per state, the arm's motions (of which settling), the gripper's, and
// their floors; the rest of the cycle is looking (scans) and waiting.
struct CycleBreakdown {
  struct Part {
    double motion_s = 0, settle_s = 0, gripper_s = 0, floor_s = 0;
    int count = 0;
  };
  std::map<std::string, Part> by_state;
  double cycle_s = 0;
  int trials = 0;

  void Add(const TrialData& d) {
    ++trials;
    cycle_s += d.cycle_s;
    for (const grab::CycleStep& step : d.steps) {
      Part& p = by_state[grab::GrabStateName(step.state)];
      ++p.count;
      (step.gripper ? p.gripper_s : p.motion_s) += step.time_s;
      p.settle_s += step.settle_s;
      p.floor_s += step.floor_s;
    }
  }
  void Print() const {
    if (trials == 0) return;
    std::fprintf(stderr,
                 "\ncycle breakdown, mean of %d successful lockstep trials (simulated s): cycle "
                 "%.2f\n  %-9s %7s %7s %7s %7s %6s\n",
                 trials, cycle_s / trials, "state", "arm", "settle", "gripper", "floor", "moves");
    double moving = 0;
    for (const auto& [state, p] : by_state) {
      std::fprintf(stderr, "  %-9s %7.2f %7.2f %7.2f %7.2f %6.1f\n", state.c_str(),
                   p.motion_s / trials, p.settle_s / trials, p.gripper_s / trials,
                   p.floor_s / trials, static_cast<double>(p.count) / trials);
      moving += p.motion_s + p.gripper_s;
    }
    std::fprintf(stderr, "  looking and waiting (the rest): %.2f\n", (cycle_s - moving) / trials);
  }
};

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() + std::chrono::microseconds(static_cast<long>(s * 1e6));
}

std::string g_server_log = "/dev/null";

// As common/status.h names the codes (the lockstep trials' refusals), for grouping: gRPC's codes
// are the canonical ones, number for number.
std::string GrpcCodeName(grpc::StatusCode code) {
  return std::string(StatusCodeName(static_cast<StatusCode>(code)));
}

// The simulated time now, from the twin's truth (no events).
double SimNow(v1::ArmPlanner::Stub& arm) {
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(10));
  v1::GetSimTruthRequest req;
  req.set_events_after(std::numeric_limits<std::uint64_t>::max() / 2);
  v1::SimTruth truth;
  return arm.GetSimTruth(&ctx, req, &truth).ok() ? truth.time_s() : -1;
}

TrialData RunPty(const ArmModel& model, const Scene& s) {
  TrialData d;
  char path[] = "/tmp/armplan_campaign_XXXXXX.yaml";
  const int fd = mkstemps(path, 5);
  if (fd < 0) {
    d.error = "cannot create the scene file";
    return d;
  }
  close(fd);
  std::ofstream(path) << ToSceneYaml(model, s);
  bench::ServerProcess server;
  server.stderr_path = g_server_log;
  const bool started =
      server.Start({"--sim", "--scene", path, "--sim-speed", StrFormat("%g", kSimSpeed)});
  std::remove(path);
  if (!started) {
    d.error = "the server did not start";
    return d;
  }
  auto arm = v1::ArmPlanner::NewStub(
      grpc::CreateChannel(server.address, grpc::InsecureChannelCredentials()));
  auto truth_now = [&](v1::SimTruth* truth) {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(10));
    return arm->GetSimTruth(&ctx, v1::GetSimTruthRequest(), truth).ok();
  };
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(60));
    v1::HomeResponse res;
    if (const grpc::Status st = arm->Home(&ctx, v1::HomeRequest(), &res); !st.ok()) {
      d.error = "Home: " + st.error_message();
      server.Stop();
      return d;
    }
  }
  usleep(static_cast<useconds_t>(1e6 / kSimSpeed));  // 1 s (simulated) for the arm to settle
  v1::SimTruth before;
  truth_now(&before);
  const auto target_xy = [](const v1::SimTruth& t, double* x, double* y) {
    for (const v1::SimObject& o : t.objects()) {
      if (o.name() != kTarget) continue;
      *x = o.position().x_m();
      *y = o.position().y_m();
      return true;
    }
    return false;
  };
  d.have_start = target_xy(before, &d.start_x_m, &d.start_y_m);
  const double w0 = WallS();
  v1::GrabRequest req;
  req.set_nearest(true);
  req.mutable_place()->set_x_m(s.place_x_m);
  req.mutable_place()->set_y_m(s.place_y_m);
  grpc::ClientContext grab_ctx;
  grab_ctx.set_deadline(Deadline(240));
  std::unique_ptr<grpc::ClientReader<v1::GrabEvent>> reader = arm->Grab(&grab_ctx, req);
  v1::GrabEvent e, last;
  bool any = false;
  while (reader->Read(&e)) {
    any = true;
    if (e.state() == v1::GRAB_STATE_GRIP && d.grip_s < 0) {
      v1::SimTruth at_grip;
      if (truth_now(&at_grip)) {
        d.grip_s = at_grip.time_s();
        d.have_at_grip = target_xy(at_grip, &d.grip_x_m, &d.grip_y_m);
      } else {
        d.grip_s = SimNow(*arm);
      }
    }
    if (e.previous_state() == v1::GRAB_STATE_RELEASE && d.released_s < 0) {
      d.released_s = SimNow(*arm);
    }
    d.log.push_back(StrFormat("%s -> %s [%s] %s",
                              v1::GrabState_Name(e.previous_state()).substr(11).c_str(),
                              v1::GrabState_Name(e.state()).substr(11).c_str(),
                              e.condition().c_str(), e.message().c_str()));
    last = e;
  }
  const grpc::Status end = reader->Finish();
  d.compute_s = WallS() - w0;  // wall time of the whole grab (not split: reported in cycle only)
  usleep(static_cast<useconds_t>(1e6 / kSimSpeed));  // 1 s of simulated time to come to rest
  v1::SimTruth truth;
  if (!truth_now(&truth)) {
    d.error = "GetSimTruth failed";
    server.Stop();
    return d;
  }
  d.cycle_s = truth.time_s() - before.time_s() - 1.0;
  for (int j = 0; j < 4 && j < before.joints_rad_size() && j < truth.joints_rad_size(); ++j) {
    d.joints_moved_rad =
        std::max(d.joints_moved_rad, std::abs(before.joints_rad(j) - truth.joints_rad(j)));
  }
  for (const v1::SimObject& o : truth.objects()) {
    if (o.name() != kTarget) continue;
    d.have_target = true;
    d.target_x_m = o.position().x_m();
    d.target_y_m = o.position().y_m();
    d.tilt_rad = o.tilt_rad();
    d.tipped = o.tipped();
    d.grasped = o.grasped();
  }
  if (!d.have_at_grip && d.have_target) {
    d.have_at_grip = true;
    d.grip_x_m = d.target_x_m;
    d.grip_y_m = d.target_y_m;
  }
  d.events.reserve(static_cast<std::size_t>(truth.events_size()));
  for (const v1::SimEvent& ev : truth.events()) {
    d.events.push_back({ev.time_s(), ev.kind(), ev.object(), ev.detail()});
  }
  if (!end.ok() || !any || !last.final()) {
    d.refused = true;
    d.refusal = end.ok() ? "stream ended without a final event"
                         : GrpcCodeName(end.error_code()) + ": " + end.error_message();
  } else {
    d.outcome = v1::GrabOutcome_Name(last.outcome()).substr(std::strlen("GRAB_OUTCOME_"));
    d.message = last.message();
  }
  if (!server.Stop()) d.message += " (the server did not exit on SIGTERM)";
  return d;
}

struct FamilySpec {
  const char* name;
  int trials, quick_trials;
  unsigned seed;
  const char* what;  // for the metric's description
};

const FamilySpec kFamilies[] = {
    {"thin", 60, 10, 1501, "radius 10-16 mm, reach 0.16-0.28 m, 20-63 deg off the axis"},
    {"wide", 60, 10, 1502, "radius 17 mm to 2 mm inside the level grasp's limit"},
    {"clutter", 60, 10, 1503, "a static post on the transfer's arc, or beside the target"},
    {"edge", 60, 10, 1504, "inner end of the reach, outer end, a few mm past the level reach"},
    {"shadow", 40, 10, 1505, "behind the upper arm at neutral (LIDAR bearing within 8 deg)"},
    {"too_wide", 30, 5, 1506, "radius 5 mm past the level grasp's limit to 55 mm: refused"},
    {"moving", 48, 8, 1507, "15 mm, carried at 5/10/15/20 mm/s across or along the line of sight"},
    {"nudge", 40, 6, 1508,
     "seen 10-20 mm farther; half slide at a touch (friction 0.05-0.15), half tip (50 g)"},
    {"offcentre", 40, 6, 1509, "range bias 10-20 mm either way along the line of sight"},
};

std::string g_only_family;

void Campaign() {
  auto loaded = LoadArmModel(std::string(ARMPLAN_SOURCE_DIR) + "/config/crustcrawler_ax18a.yaml");
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", loaded.status().ToString().c_str());
    return;
  }
  const ArmModel& model = *loaded;
  const Geometry geometry(model);
  struct Tally {
    int trials = 0, ok = 0;
  };
  std::map<std::string, Tally> family, pty_tally;
  Tally graspable, refusal, pty;
  int tipped = 0, touched = 0, pushed_after = 0, succeeded_not_placed = 0, refused_graspable = 0;
  std::vector<double> cycles, place_errors_mm, cycle_vs_floor;
  CycleBreakdown breakdown;
  std::map<int, Tally> moving_by_speed;  // [mm/s]
  double max_push_mm = 0;                // static targets: truth start -> GRIP (or the end)
  int nudge_tipped = 0;
  int push_trials = 0;
  double compute_s = 0, motion_s = 0;
  std::map<std::string, std::vector<std::string>> failures;  // cause -> trials
  std::map<std::string, int> outcomes;
  const double w_start = WallS();
  for (const FamilySpec& f : kFamilies) {
    if (!g_only_family.empty() && g_only_family != f.name) continue;
    Rng rng(f.seed);
    const int n = bench::Quick() ? f.quick_trials : f.trials;
    const double wf = WallS();
    for (int i = 0; i < n; ++i) {
      const Scene s = MakeScene(geometry, f.name, i, rng);
      g_trace_now = i == g_trace_trial;
      if (g_trace_now && s.pty) std::fprintf(stderr, "--trace %d: a pty trial, not traced\n", i);
      const TrialData d = s.pty ? RunPty(model, s) : RunLockstep(model, s);
      const Verdict v = Judge(s, d);
      Tally& t = family[f.name];
      ++t.trials;
      t.ok += v.success ? 1 : 0;
      if (s.pty) {
        ++pty.trials;
        pty.ok += v.success ? 1 : 0;
      }
      if (s.graspable) {
        ++graspable.trials;
        graspable.ok += v.success ? 1 : 0;
        refused_graspable += d.refused ? 1 : 0;
      } else {
        ++refusal.trials;
        refusal.ok += v.success ? 1 : 0;
      }
      tipped += v.tipped ? 1 : 0;
      if (s.family == "nudge") nudge_tipped += v.tipped ? 1 : 0;
      if (s.speed_mm_s > 0) {
        Tally& m = moving_by_speed[static_cast<int>(std::lround(s.speed_mm_s))];
        ++m.trials;
        m.ok += v.success ? 1 : 0;
      }
      if (s.vx == 0 && s.vy == 0 && s.graspable && d.have_start && d.have_at_grip) {
        const double push_mm =
            1000 * std::hypot(d.grip_x_m - d.start_x_m, d.grip_y_m - d.start_y_m);
        max_push_mm = std::max(max_push_mm, push_mm);
        ++push_trials;
        if (push_mm > 30) {
          std::fprintf(stderr, "pushed %.1f mm before the grip: %s\n", push_mm,
                       s.Describe().c_str());
        }
      }
      touched += v.touched_before_grip ? 1 : 0;
      pushed_after += v.pushed_after_release ? 1 : 0;
      succeeded_not_placed += v.succeeded_not_placed ? 1 : 0;
      ++outcomes[d.refused ? "(refused)" : d.outcome.empty() ? "(no run)" : d.outcome];
      if (v.place_error_m >= 0) place_errors_mm.push_back(1000 * v.place_error_m);
      if (v.success && s.graspable) cycles.push_back(d.cycle_s);
      if (v.success && s.graspable && d.floor_s > 0 && s.vx == 0 && s.vy == 0) {
        cycle_vs_floor.push_back(d.cycle_s / d.floor_s);
        breakdown.Add(d);
      }
      if (!s.pty && !d.refused && d.error.empty()) {
        compute_s += d.compute_s;
        motion_s += d.cycle_s;
      }
      if (!v.success) {
        std::fprintf(stderr,
                     "FAILED %s\n    grip depth %+.1f mm, tilt after the lift %.3f rad; pitch %+.3f "
                     "rad at the lift, %+.3f at the release, tilt then %.3f\n    %s\n",
                     s.Describe().c_str(), 1e3 * d.grip_depth_m, d.lift_tilt_rad,
                     d.grip_pitch_rad, d.release_pitch_rad, d.release_tilt_rad, v.why.c_str());
        for (const std::string& line : d.log) {
          std::fprintf(stderr, "      | %s\n", line.substr(0, 220).c_str());
        }
        failures[std::string(f.name) + ": " + v.cause].push_back(
            StrFormat("#%d%s", i, s.pty ? "(pty)" : ""));
      } else {
        std::fprintf(stderr,
                     "ok %s: grip depth %+.1f mm, tilt after the lift %.3f rad; pitch %+.3f rad at "
                     "the lift, %+.3f at the release, tilt then %.3f\n",
                     s.Describe().c_str(), 1e3 * d.grip_depth_m, d.lift_tilt_rad,
                     d.grip_pitch_rad, d.release_pitch_rad, d.release_tilt_rad);
      }
      if (v.success && (v.touched_before_grip || v.pushed_after_release)) {
        std::fprintf(stderr, "succeeded, but %s: %s\n   %s\n",
                     v.touched_before_grip ? "touched before the grip" : "pushed after the release",
                     s.Describe().c_str(), EventsText(d.events).c_str());
      }
    }
    std::fprintf(stderr, "family %-9s %3d/%-3d succeeded (%.0f s wall)\n", f.name,
                 family[f.name].ok, family[f.name].trials, WallS() - wf);
  }
  std::fprintf(stderr, "\nfailures by cause:\n");
  for (const auto& [cause, trials] : failures) {
    std::string list;
    for (const std::string& t : trials) list += " " + t;
    std::fprintf(stderr, "%4zu x %s:%s\n", trials.size(), cause.c_str(), list.c_str());
  }
  for (const auto& [name, k] : outcomes) std::fprintf(stderr, "outcome %s: %d\n", name.c_str(), k);
  breakdown.Print();
  std::fprintf(stderr, "campaign wall time %.0f s\n", WallS() - w_start);

  auto rate = [](const Tally& t) {
    return t.trials > 0 ? static_cast<double>(t.ok) / t.trials : 0;
  };
  for (const FamilySpec& f : kFamilies) {
    if (!family.count(f.name)) continue;
    const Tally& t = family.at(f.name);
    const std::string name = f.name;
    bench::Metric("grab.family." + name + ".success_rate", rate(t), "ratio",
                  StrFormat("%s: %d trials (%d through the ptys); %s", f.name, t.trials,
                            (t.trials + 1) / kPtyEvery, f.what) +
                      (name == "too_wide" ? "; success = refused with no motion, no twin event"
                                          : "; grabbed and placed upright within 25 mm"));
  }
  if (family.count("moving")) {
    bench::Metric("grab.moving.success_rate", rate(family.at("moving")), "ratio",
                  "targets carried at 5-20 mm/s grabbed and placed (= grab.family.moving)");
    for (const auto& [speed, t] : moving_by_speed) {
      bench::Metric(StrFormat("grab.moving.%dmm_s.success_rate", speed), rate(t), "ratio",
                    StrFormat("targets carried at %d mm/s, %d trials", speed, t.trials));
    }
  }
  if (family.count("nudge")) {
    bench::Metric("grab.nudge.success_rate", rate(family.at("nudge")), "ratio",
                  "targets a touch slides or tips, seen 10-20 mm farther (= grab.family.nudge)");
    bench::Metric("grab.nudge.tipped_count", nudge_tipped, "count",
                  "nudge trials in which an object tipped over");
  }
  if (family.count("offcentre")) {
    bench::Metric("grab.offcentre.success_rate", rate(family.at("offcentre")), "ratio",
                  "range bias 10-20 mm either way (= grab.family.offcentre)");
  }
  bench::Metric("grab.max_push_before_grip_mm", max_push_mm, "mm",
                StrFormat("static targets, %d trials: the twin's truth, how far the target stood "
                          "from its start when GRIP began (or at the end, without a GRIP)",
                          push_trials));
  bench::Metric("grab.success_rate", rate(graspable), "ratio",
                StrFormat("all graspable families, %d trials: SUCCEEDED and by the twin's truth "
                          "placed upright within 25 mm, no touch before GRIP, no other contact",
                          graspable.trials));
  bench::Metric("grab.refusal.correct_rate", rate(refusal), "ratio",
                "too-wide targets refused before any motion (joints still, no twin event)");
  bench::Metric("grab.refused_graspable_count", refused_graspable, "count",
                "graspable targets the grab refused (NOT_FOUND, OUT_OF_RANGE, ...)");
  bench::Metric("grab.pty.success_rate", rate(pty), "ratio",
                StrFormat("the %d trials through armplan-server --sim and the gRPC Grab "
                          "(real drivers over the ptys, sim speed %g)",
                          pty.trials, kSimSpeed));
  bench::Metric("grab.tipped_count", tipped, "count", "trials in which an object tipped over");
  bench::Metric("grab.target_touched_before_grip", touched, "count",
                "trials whose target the twin saw pushed, tipped or hit before GRIP began");
  bench::Metric("grab.place_error_mm.p95", bench::Summarize(place_errors_mm).p95, "mm",
                StrFormat("target standing upright after the release: distance from the place "
                          "point, p95 of %zu",
                          place_errors_mm.size()));
  bench::Metric("grab.pushed_after_release", pushed_after, "count",
                "trials whose placed cylinder the twin saw pushed or tipped after RELEASE");
  bench::Metric("grab.succeeded_not_placed", succeeded_not_placed, "count",
                "trials the grab reported SUCCEEDED that the twin's truth judges not placed");
  bench::Metric("grab.cycle_s.median", bench::Summarize(cycles).median, "s",
                "neutral to neutral, simulated time, successful graspable trials");
  bench::Metric("grab.cycle_vs_floor.median", bench::Summarize(cycle_vs_floor).median, "ratio",
                StrFormat("successful static lockstep trials (%zu): the cycle over its physical "
                          "floor, the sum of each motion's least time along the same path at "
                          "100 %% of the config's joint limits and each gripper move at its "
                          "moving speed (server/grab/cycle_floor.h)",
                          cycle_vs_floor.size()));
  bench::Metric("grab.planner_fraction", motion_s > 0 ? compute_s / motion_s : 0, "ratio",
                "lockstep: controller wall time outside physics (planning, IK, perception: an "
                "upper bound on planning) / simulated grab time");
  bench::Metric("grab.campaign_trials", graspable.trials + refusal.trials, "count",
                StrFormat("trials, %d of them through the ptys; sigma %.0f mm, bias within "
                          "+-%.0f mm",
                          pty.trials, 1000 * kSigmaM, 1000 * kMaxBiasM));
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--family") == 0 && has_value) {
      g_only_family = argv[++i];
    } else if (std::strcmp(argv[i], "--server-log") == 0 && has_value) {
      g_server_log = argv[++i];
    } else if (std::strcmp(argv[i], "--trace") == 0 && has_value) {
      g_trace_trial = std::atoi(argv[++i]);
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (!g_only_family.empty() &&
      std::none_of(std::begin(kFamilies), std::end(kFamilies),
                   [](const FamilySpec& f) { return g_only_family == f.name; })) {
    std::string names;
    for (const FamilySpec& f : kFamilies) names += std::string(names.empty() ? "" : ", ") + f.name;
    std::fprintf(stderr, "--family: expected one of %s, got '%s'\n", names.c_str(),
                 g_only_family.c_str());
    return 2;
  }
  signal(SIGPIPE, SIG_IGN);
  return armplan::bench::Main(static_cast<int>(rest.size()), rest.data(), Campaign);
}
