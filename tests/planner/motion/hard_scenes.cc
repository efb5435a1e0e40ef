// The hard scene families of issue 19 (see the header for what each one is).
#include "tests/planner/motion/hard_scenes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace armplan::testing {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kPostPaddingM = 0.002;    // as the perception pipeline pads detected cylinders
constexpr double kWristRollRad = kPi / 2;  // jaws horizontal, as every level grasp

ArmJoints LerpJoints(const ArmJoints& a, const ArmJoints& b, double t) {
  ArmJoints q;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + t * (b[i] - a[i]);
  return q;
}

double ClampYaw(double yaw) { return std::clamp(yaw, -2.4, 2.4); }

}  // namespace

const std::vector<std::string>& HardFamilies() {
  static const std::vector<std::string> f = {"forest", "gap", "carry", "shelf"};
  return f;
}

HardSceneGenerator::HardSceneGenerator(OmplReference* reference, std::uint64_t seed,
                                       HardSceneOptions options)
    : ref_(reference),
      options_(options),
      model_(reference->world().kinematics().model()),
      kin_(model_),
      rng_(seed) {}

HardProblem HardSceneGenerator::Make(const std::string& family) {
  HardSceneCounts& n = counts_[family];
  for (;;) {
    ++n.candidates;
    HardProblem p;
    p.family = family;
    motion::PlanRequest& r = p.request;
    if (!MakeCandidate(family, &r) || !EndsValid(r)) {
      ++n.invalid_start_or_goal;
      continue;
    }
    p.straight_line_valid = ref_->StraightLineValid(r.start_rad, r.goal.joints_rad);
    const OmplReference::Outcome o = ref_->Solve({.start_rad = r.start_rad,
                                                  .goal_rad = r.goal.joints_rad,
                                                  .scene = r.scene,
                                                  .jaw_opening_m = r.jaw_opening_m,
                                                  .algorithm = OmplReference::Algorithm::kRrtStar,
                                                  .budget_s = options_.oracle_budget_s,
                                                  .stop_at_first_solution = true,
                                                  .simplify = false,
                                                  .seed = static_cast<std::uint32_t>(rng_())});
    if (!o.solved) {
      ++n.oracle_failed;
      continue;
    }
    p.oracle_solve_s = o.solve_s;
    ++n.kept;
    return p;
  }
}

bool HardSceneGenerator::MakeCandidate(const std::string& family, motion::PlanRequest* r) {
  r->time_budget_s = options_.plan_budget_s;
  r->seed = static_cast<std::uint32_t>(rng_());
  r->jaw_opening_m = 0.07;
  if (family == "forest") return Forest(r);
  if (family == "gap") return Gap(r);
  if (family == "carry") return Carry(r);
  if (family == "shelf") return Shelf(r);
  return false;
}

bool HardSceneGenerator::LevelPose(double r_min, double r_max, double yaw_min, double yaw_max,
                                   double jaw_m, Pose* out) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    const double yaw = U(yaw_min, yaw_max), reach = U(r_min, r_max);
    const kinematics::IkResult ik = kin_.SolveFourVector(
        {reach * std::cos(yaw), reach * std::sin(yaw)},
        {.jaw_opening_m = jaw_m, .wrist_roll_rad = kWristRollRad, .allow_back = false});
    if (!ik.ok()) continue;
    const kinematics::IkSolution& s =
        ik.solutions()[static_cast<std::size_t>(I(0, static_cast<int>(ik.solutions().size()) - 1))];
    out->q = s.joints_rad;
    out->gripper_m = s.gripper_center_m;
    return true;
  }
  return false;
}

HardSceneGenerator::Pose HardSceneGenerator::Start(double yaw_min, double yaw_max, double jaw_m) {
  Pose p;
  p.q = {U(yaw_min, yaw_max), 0.0, kPi / 2, 0.0};  // home: upper arm up, forearm level
  p.gripper_m = kin_.GripperCenter(p.q, model_.GripperReachFromJawOpening(jaw_m));
  if (U(0, 1) < 0.5) LevelPose(0.15, 0.33, yaw_min, yaw_max, jaw_m, &p);
  return p;
}

collision::CylinderObstacle HardSceneGenerator::PostOnSweep(const ArmJoints& a, const ArmJoints& b,
                                                            double r_min, double r_max,
                                                            bool held_object,
                                                            const std::string& name) {
  const ArmJoints q = LerpJoints(a, b, U(0.25, 0.75));
  Eigen::Vector3d p;
  double top_m;
  if (held_object) {
    // The held object hangs around the gripper centre: a post whose top is above its bottom.
    const double reach = model_.GripperReachFromJawOpening(ref_->world().jaw_opening_m());
    p = kin_.GripperCenter(q, reach);
    const double half_height = 0.5 * ref_->world().scene().attached->height_m;
    top_m = p.z() - half_height + U(0.01, 0.1);
  } else {
    const std::array<collision::Capsule, collision::kNumLinkCapsules> caps =
        ref_->world().LinkCapsules(q);
    const collision::Capsule& c = caps[static_cast<std::size_t>(I(1, 2))];  // forearm or palm
    p = c.a_m + U(0, 1) * (c.b_m - c.a_m);
    top_m = p.z() + U(0.05, 0.25);
  }
  const double radius = U(r_min, r_max), off = U(0, 0.3 * radius), dir = U(-kPi, kPi);
  return {name,
          p.x() + off * std::cos(dir),
          p.y() + off * std::sin(dir),
          model_.collision.ground_z_m,
          top_m,
          radius,
          kPostPaddingM};
}

bool HardSceneGenerator::EndsValid(const motion::PlanRequest& r) {
  if (!ref_->SetScene(r.scene, r.jaw_opening_m).ok()) return false;
  return ref_->StateValid(r.start_rad) && ref_->StateValid(r.goal.joints_rad);
}

bool HardSceneGenerator::AddIfValid(motion::PlanRequest* r, const collision::CylinderObstacle& c) {
  r->scene.cylinders.push_back(c);
  if (EndsValid(*r)) return true;
  r->scene.cylinders.pop_back();
  return false;
}

bool HardSceneGenerator::AddIfValid(motion::PlanRequest* r, const collision::BoxObstacle& b) {
  r->scene.boxes.push_back(b);
  if (EndsValid(*r)) return true;
  r->scene.boxes.pop_back();
  return false;
}

// Posts as the LIDAR reports them (upright cylinders standing on the ground, fitted radius,
// padded); 3-5 stand on the straight motion's sweep, the rest anywhere around the arm.
bool HardSceneGenerator::Forest(motion::PlanRequest* r) {
  Pose goal;
  if (!LevelPose(0.2, 0.32, -1.2, 1.2, r->jaw_opening_m, &goal)) return false;
  const double side = U(0, 1) < 0.5 ? -1 : 1;
  const double yaw0 = ClampYaw(goal.q[0] + side * U(0.6, 2.0));
  const Pose start = Start(yaw0 - 0.1, yaw0 + 0.1, r->jaw_opening_m);
  r->start_rad = start.q;
  r->goal = motion::PlanGoal::Joints(goal.q);
  if (!EndsValid(*r)) return false;
  const int total = I(10, 30), blockers = I(3, 5);
  int placed = 0;
  for (int i = 0; i < blockers; ++i) {
    for (int attempt = 0; attempt < 10; ++attempt) {
      if (AddIfValid(r, PostOnSweep(r->start_rad, goal.q, 0.015, 0.06, false,
                                    "post" + std::to_string(placed)))) {
        ++placed;
        break;
      }
    }
  }
  while (placed < total) {
    bool added = false;
    for (int attempt = 0; attempt < 20 && !added; ++attempt) {
      const double rr = U(0.12, 0.5), a = U(-kPi, kPi);
      const double x = rr * std::cos(a), y = rr * std::sin(a);
      if (x < 0.08 && std::abs(y) < 0.18) continue;  // on the deck
      added = AddIfValid(r, collision::CylinderObstacle{"post" + std::to_string(placed), x, y,
                                                        model_.collision.ground_z_m, U(-0.05, 0.3),
                                                        U(0.015, 0.06), kPostPaddingM});
    }
    if (!added) break;
    ++placed;
  }
  return placed >= 10;
}

// Two tall posts on either side of the goal's palm; the gap between their padded surfaces is
// 1.2-2x the padded forearm's diameter. The jaws are nearly closed (20 mm) so that the fingers
// are no wider than the palm.
bool HardSceneGenerator::Gap(motion::PlanRequest* r) {
  r->jaw_opening_m = 0.02;
  Pose goal;
  if (!LevelPose(0.24, 0.32, -1.0, 1.0, r->jaw_opening_m, &goal)) return false;
  const double side = U(0, 1) < 0.5 ? -1 : 1;
  const double yaw0 = ClampYaw(goal.q[0] + side * U(0.5, 1.5));
  r->start_rad = Start(yaw0 - 0.1, yaw0 + 0.1, r->jaw_opening_m).q;
  r->goal = motion::PlanGoal::Joints(goal.q);
  if (!EndsValid(*r)) return false;
  const LinkShape& forearm = model_.collision.forearm;
  const double width_m = 2 * (forearm.radius_m + forearm.padding_m);
  const double gap_m = U(1.2, 2.0) * width_m;
  const double radius = U(0.015, 0.03);
  const collision::Capsule palm = ref_->world().LinkCapsules(goal.q)[2];
  for (int attempt = 0; attempt < 10; ++attempt) {
    const Eigen::Vector3d p = palm.a_m + U(0.2, 1.0) * (palm.b_m - palm.a_m);
    const double yaw = std::atan2(p.y(), p.x());
    const Eigen::Vector2d tangent(-std::sin(yaw), std::cos(yaw));
    const double off = 0.5 * gap_m + radius + kPostPaddingM;
    motion::PlanRequest candidate = *r;
    for (double s : {-1.0, 1.0}) {
      const Eigen::Vector2d c = p.head<2>() + s * off * tangent;
      candidate.scene.cylinders.push_back({s < 0 ? "gap_right" : "gap_left", c.x(), c.y(),
                                           model_.collision.ground_z_m, 0.45, radius,
                                           kPostPaddingM});
    }
    if (EndsValid(candidate)) {
      *r = candidate;
      return true;
    }
  }
  return false;
}

// A held cylinder carried between two level poses around the vehicle; 1-4 posts stand on the
// object's straight sweep, up to 6 more anywhere.
bool HardSceneGenerator::Carry(motion::PlanRequest* r) {
  const double obj_r = U(0.015, 0.025);
  r->jaw_opening_m = 2 * obj_r + 0.004;
  Pose start, goal;
  if (!LevelPose(0.2, 0.3, -2.3, 2.3, r->jaw_opening_m, &start)) return false;
  for (int attempt = 0;; ++attempt) {
    if (attempt == 20) return false;
    if (!LevelPose(0.2, 0.3, -2.3, 2.3, r->jaw_opening_m, &goal)) return false;
    if (std::abs(goal.q[0] - start.q[0]) >= 0.8) break;
  }
  // The object hangs below the gripper centre: it must stay 1 cm above the ground at both ends.
  const double low_m = std::min(start.gripper_m.z(), goal.gripper_m.z());
  const double height_m = std::min(U(0.06, 0.12), 2 * (low_m - model_.collision.ground_z_m - 0.01));
  if (height_m < 0.04) return false;
  r->scene.attached = collision::AttachedCylinder{obj_r, height_m, 0.002};
  r->start_rad = start.q;
  r->goal = motion::PlanGoal::Joints(goal.q);
  if (!EndsValid(*r)) return false;
  const int blockers = I(1, 4), clutter = I(0, 6);
  int placed = 0;
  for (int i = 0; i < blockers; ++i) {
    for (int attempt = 0; attempt < 10; ++attempt) {
      if (AddIfValid(r, PostOnSweep(start.q, goal.q, 0.015, 0.04, true,
                                    "post" + std::to_string(placed)))) {
        ++placed;
        break;
      }
    }
  }
  for (int i = 0; i < clutter; ++i) {
    const double rr = U(0.15, 0.45), a = U(-kPi, kPi);
    const double x = rr * std::cos(a), y = rr * std::sin(a);
    if (x < 0.08 && std::abs(y) < 0.18) continue;  // on the deck
    placed += AddIfValid(r, collision::CylinderObstacle{"post" + std::to_string(placed), x, y,
                                                        model_.collision.ground_z_m, U(-0.05, 0.2),
                                                        U(0.015, 0.05), kPostPaddingM});
  }
  return placed >= 1;
}

// A board above the goal's gripper and two walls beside it, open towards the arm: the gripper
// must come in under the board, between the walls.
bool HardSceneGenerator::Shelf(motion::PlanRequest* r) {
  Pose goal;
  if (!LevelPose(0.22, 0.3, -1.0, 1.0, r->jaw_opening_m, &goal)) return false;
  const double side = U(0, 1) < 0.5 ? -1 : 1;
  const double yaw0 = ClampYaw(goal.q[0] + side * U(0.3, 1.5));
  r->start_rad = Start(yaw0 - 0.1, yaw0 + 0.1, r->jaw_opening_m).q;
  r->goal = motion::PlanGoal::Joints(goal.q);
  if (!EndsValid(*r)) return false;
  const double yaw = std::atan2(goal.gripper_m.y(), goal.gripper_m.x());
  const double reach = goal.gripper_m.head<2>().norm();
  const Eigen::Vector2d radial(std::cos(yaw), std::sin(yaw)),
      tangent(-std::sin(yaw), std::cos(yaw));
  const double ground = model_.collision.ground_z_m, thick = 0.012;
  const double r_out = reach + U(0.04, 0.08), width = U(0.16, 0.24);
  const double bottom = goal.gripper_m.z() + U(0.045, 0.08), half_gap = U(0.065, 0.095);
  // The board's inner edge moves out until it clears the rising forearm of the goal pose.
  for (double r_in = reach - U(0.04, 0.08); r_in < reach; r_in += 0.01) {
    motion::PlanRequest candidate = *r;
    const double mid = 0.5 * (r_in + r_out), len = r_out - r_in;
    const Eigen::Vector2d c = mid * radial;
    candidate.scene.boxes.push_back(
        {"board", {c.x(), c.y(), bottom + 0.5 * thick}, {len, width, thick}, yaw, 0.002});
    for (double s : {-1.0, 1.0}) {
      const Eigen::Vector2d w = c + s * (half_gap + 0.5 * thick) * tangent;
      candidate.scene.boxes.push_back({s < 0 ? "wall_right" : "wall_left",
                                       {w.x(), w.y(), 0.5 * (ground + bottom)},
                                       {len, thick, bottom - ground},
                                       yaw,
                                       0.002});
    }
    if (EndsValid(candidate)) {
      *r = candidate;
      return true;
    }
  }
  return false;
}

}  // namespace armplan::testing
