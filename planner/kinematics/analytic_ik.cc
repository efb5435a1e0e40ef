// Analytic inverse kinematics: the seed's three-vector (Fig. 4-5) and four-vector (Fig. 7-8)
// models, derived again (docs/KINEMATICS.md). Corrections to the seed as printed:
//   * Fig. 5(a) theta = acos(x / sqrt(x^2 + y^2)) cannot tell left from right: atan2(y, x).
//   * Fig. 5(e) divides by |P|; the law of sines in the triangle S-E-G needs |P_A|, and asin
//     loses the obtuse case: we use atan2(|C| sin k, |B| + |C| cos k) instead.
//   * Fig. 5(c)/(f) give one elbow branch; both (and the over-the-back pair) are returned.
//   * Fig. 8(a)'s budget subtracts |C| cos(pi/2 - delta) = |C| sin(delta) = |D|, the horizontal
//     shadow of C when C_new hangs straight down; Fig. 8(c) then gives the elevation of B as
//     +-acos(budget / |B|): two branches, and the grasp height is an output.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "common/str_format.h"
#include "planner/kinematics/arm_kinematics.h"

namespace armplan::kinematics {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kHalfPi = std::numbers::pi / 2;
constexpr double kLimitSlackRad = 1e-12;  // tolerates round-off of a pose exactly at a limit

// Wraps an angle known to lie within (-3 pi, 3 pi] into (-pi, pi] without a division.
inline double Wrap(double a) {
  if (a > kPi) a -= 2 * kPi;
  if (a > kPi) a -= 2 * kPi;
  if (a <= -kPi) a += 2 * kPi;
  if (a <= -kPi) a += 2 * kPi;
  return a;
}

// atan2(y, x) for a known r = |(x, y)| > 0, through whichever of asin and acos is well
// conditioned (argument within +-1/sqrt(2)); agrees with atan2 to a few ulp and is cheaper.
inline double Atan2WithNorm(double y, double x, double r) {
  if (std::abs(x) >= std::abs(y)) {
    const double a = std::asin(y / r);
    return x >= 0 ? a : (y >= 0 ? kPi - a : -kPi - a);
  }
  const double a = std::acos(x / r);
  return y >= 0 ? a : -a;
}

inline IkBranch MakeBranch(int side, bool elbow_up) {
  return static_cast<IkBranch>(2 * side + (elbow_up ? 0 : 1));
}

// Records a JOINT_LIMITS rejection and returns true when the side's base yaw is outside
// [min_rad, max_rad] (both IK models test it first).
inline bool RejectYaw(double yaw, int side, double min_rad, double max_rad, IkResult* result) {
  if (!(yaw < min_rad - kLimitSlackRad || yaw > max_rad + kLimitSlackRad)) return false;
  result->AddRejection({IkStatus::kJointLimits, MakeBranch(side, true), Joint::kBaseYaw, yaw,
                        yaw < min_rad ? min_rad : max_rad});
  return true;
}

}  // namespace

const char* IkBranchName(IkBranch branch) {
  switch (branch) {
    case IkBranch::kFrontElbowUp: return "front elbow-up";
    case IkBranch::kFrontElbowDown: return "front elbow-down";
    case IkBranch::kBackElbowUp: return "back elbow-up";
    case IkBranch::kBackElbowDown: return "back elbow-down";
  }
  return "unknown";
}

const char* IkStatusName(IkStatus status) {
  switch (status) {
    case IkStatus::kSolved: return "SOLVED";
    case IkStatus::kInvalidInput: return "INVALID_INPUT";
    case IkStatus::kTooFar: return "TOO_FAR";
    case IkStatus::kTooClose: return "TOO_CLOSE";
    case IkStatus::kJawOutOfRange: return "JAW_OUT_OF_RANGE";
    case IkStatus::kOutsideHeightWindow: return "OUTSIDE_HEIGHT_WINDOW";
    case IkStatus::kJointLimits: return "JOINT_LIMITS";
  }
  return "UNKNOWN";
}

IkStatus IkResult::status() const {
  if (ok()) return IkStatus::kSolved;
  // The most telling reason is the one that got furthest: a bad request first, then a limit
  // on the shoulder or elbow, the height window, plain reach, and last a base-yaw limit (which
  // only says that a side was not even tried).
  auto rank = [](const IkRejection& r) {
    switch (r.status) {
      case IkStatus::kInvalidInput: return 6;
      case IkStatus::kJawOutOfRange: return 5;
      case IkStatus::kJointLimits: return r.joint == Joint::kBaseYaw ? 1 : 4;
      case IkStatus::kOutsideHeightWindow: return 3;
      case IkStatus::kTooFar:
      case IkStatus::kTooClose: return 2;
      case IkStatus::kSolved: return 0;
    }
    return 0;
  };
  const IkRejection* best = nullptr;
  for (const IkRejection& r : rejections()) {
    if (!best || rank(r) > rank(*best)) best = &r;
  }
  return best ? best->status : IkStatus::kInvalidInput;
}

std::string IkResult::Message() const {
  if (ok()) return "solved: " + std::to_string(num_solutions_) + " branch(es)";
  std::string out;
  for (const IkRejection& r : rejections()) {
    std::string m;
    switch (r.status) {
      case IkStatus::kInvalidInput:
        m = StrFormat("expected finite numbers, got %g", r.value);
        break;
      case IkStatus::kJawOutOfRange:
        m = StrFormat("jaw opening %.4f m is outside the gripper's range; nearest possible %.4f m",
                      r.value, r.limit);
        break;
      case IkStatus::kTooFar:
        m = r.level_gripper
                ? StrFormat(
                      "with the gripper level the upper arm would have to span %.4f m "
                      "horizontally; it is %.4f m long (%.4f m too far)",
                      r.value, r.limit, r.value - r.limit)
                : StrFormat(
                      "target %.4f m from the shoulder; the arm reaches %.4f m (%.4f m too far)",
                      r.value, r.limit, r.value - r.limit);
        break;
      case IkStatus::kTooClose:
        m = StrFormat(
            "target %.4f m from the shoulder; the arm folds no closer than %.4f m (%.4f m "
            "too close)",
            r.value, r.limit, r.limit - r.value);
        break;
      case IkStatus::kOutsideHeightWindow:
        m = StrFormat(
            "level-gripper grasp height %.4f m is outside the height window (bound %.4f m)",
            r.value, r.limit);
        break;
      case IkStatus::kJointLimits:
        m = std::string(JointName(r.joint)) +
            StrFormat(" would be %.4f rad, beyond its limit %.4f rad", r.value, r.limit);
        break;
      case IkStatus::kSolved:
        break;
    }
    const bool per_branch = r.status == IkStatus::kJointLimits ||
                            r.status == IkStatus::kOutsideHeightWindow;
    const std::string where = per_branch ? std::string(IkBranchName(r.branch))
                                         : (static_cast<int>(r.branch) >= 2 ? "back" : "front");
    const bool whole_request =
        r.status == IkStatus::kInvalidInput || r.status == IkStatus::kJawOutOfRange;
    if (!out.empty()) out += "; ";
    out += whole_request ? m : where + ": " + m;
  }
  return out.empty() ? "no solution" : out;
}

bool ArmKinematics::JawOk(double jaw_opening_m, IkResult* result) const {
  if (!std::isfinite(jaw_opening_m)) {
    result->AddRejection({IkStatus::kInvalidInput, IkBranch::kFrontElbowUp, Joint::kGripper,
                          jaw_opening_m, 0});
    return false;
  }
  if (jaw_opening_m < jaw_range_m_[0] - 1e-12 || jaw_opening_m > jaw_range_m_[1] + 1e-12) {
    const double nearest = jaw_opening_m < jaw_range_m_[0] ? jaw_range_m_[0] : jaw_range_m_[1];
    result->AddRejection({IkStatus::kJawOutOfRange, IkBranch::kFrontElbowUp, Joint::kGripper,
                          jaw_opening_m, nearest});
    return false;
  }
  return true;
}

bool ArmKinematics::WithinLimits(const ArmJoints& q, IkBranch branch, IkResult* result) const {
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    if (q[i] < min_rad_[i] - kLimitSlackRad || q[i] > max_rad_[i] + kLimitSlackRad) {
      const double limit = q[i] < min_rad_[i] ? min_rad_[i] : max_rad_[i];
      result->AddRejection({IkStatus::kJointLimits, branch, static_cast<Joint>(i), q[i], limit});
      return false;
    }
  }
  return true;
}

IkResult ArmKinematics::SolveThreeVector(const Eigen::Vector3d& p,
                                         const ThreeVectorOptions& opt) const {
  IkResult result;
  if (!p.allFinite() || !std::isfinite(opt.wrist_roll_rad)) {
    const double bad = !std::isfinite(p.x()) ? p.x() : !std::isfinite(p.y()) ? p.y()
                     : !std::isfinite(p.z()) ? p.z() : opt.wrist_roll_rad;
    result.AddRejection({IkStatus::kInvalidInput, IkBranch::kFrontElbowUp, Joint::kBaseYaw, bad, 0});
    return result;
  }
  if (!JawOk(opt.jaw_opening_m, &result)) return result;
  const double d = model_.GripperReachFromJawOpening(opt.jaw_opening_m);
  const double c = std::sqrt(c_new_m_ * c_new_m_ + d * d);  // |C|, elbow to gripper centre
  const double delta = std::atan(d / c_new_m_);  // angle of C from the forearm axis, (0, pi/2)
  const double b = b_m_;
  const double rxy = std::sqrt(p.x() * p.x() + p.y() * p.y());
  const double theta = rxy > 0 ? Atan2WithNorm(p.y(), p.x(), rxy) : 0.0;  // Fig. 5(a), corrected
  const double pz = p.z() - a_z_m_;

  for (int side = 0; side < (opt.allow_back ? 2 : 1); ++side) {
    const double yaw = side == 0 ? theta : Wrap(theta + kPi);
    // The base yaw is known before any trigonometry: a side whose yaw is outside the limits
    // costs nothing more.
    if (RejectYaw(yaw, side, min_rad_[0], max_rad_[0], &result)) continue;
    const double pr = (side == 0 ? rxy : -rxy) - a_r_m_;  // P_A = P - A in the arm's plane
    const double l2 = pr * pr + pz * pz;
    // Law of cosines in the triangle S-E-G (Fig. 5c): k is the angle from B to C.
    const double ck = (l2 - b * b - c * c) / (2 * b * c);
    if (ck > 1 || ck < -1) {
      const bool far = ck > 1;
      result.AddRejection({far ? IkStatus::kTooFar : IkStatus::kTooClose, MakeBranch(side, true),
                           Joint::kElbow, std::sqrt(l2), far ? b + c : std::abs(b - c)});
      continue;
    }
    const double l = std::sqrt(l2);
    const double k0 = std::acos(ck);
    // Angle at S between P_A and B (Fig. 5e, corrected: in the triangle |B + C| = |P_A|, so
    // cos(beta) = (|B| + |C| cos k) / |P_A|; the printed asin over |P| is wrong twice).
    const double beta0 = l > 0 ? std::acos(std::clamp((b + c * ck) / l, -1.0, 1.0)) : 0.0;
    const double phi_a = std::atan2(pz, pr);
    for (int sigma : {-1, 1}) {  // sigma = -1: elbow up (k < 0)
      ArmJoints q;
      q[0] = yaw;
      q[1] = Wrap(kHalfPi - phi_a + sigma * beta0);
      q[2] = Wrap(delta - sigma * k0 - kHalfPi);
      q[3] = opt.wrist_roll_rad;
      const IkBranch branch = MakeBranch(side, sigma < 0);
      if (WithinLimits(q, branch, &result)) result.AddSolution({q, branch, p});
    }
  }
  return result;
}

IkResult ArmKinematics::SolveFourVector(const Eigen::Vector2d& xy,
                                        const FourVectorOptions& opt) const {
  IkResult result;
  if (!xy.allFinite() || !std::isfinite(opt.wrist_roll_rad) || std::isnan(opt.min_height_m) ||
      std::isnan(opt.max_height_m)) {
    const double bad = !std::isfinite(xy.x()) ? xy.x() : !std::isfinite(xy.y()) ? xy.y()
                                                                               : opt.wrist_roll_rad;
    result.AddRejection({IkStatus::kInvalidInput, IkBranch::kFrontElbowUp, Joint::kBaseYaw, bad, 0});
    return result;
  }
  if (!JawOk(opt.jaw_opening_m, &result)) return result;
  const double d = model_.GripperReachFromJawOpening(opt.jaw_opening_m);
  const double rxy = std::sqrt(xy.x() * xy.x() + xy.y() * xy.y());
  const double theta = rxy > 0 ? Atan2WithNorm(xy.y(), xy.x(), rxy) : 0.0;
  const double b = b_m_;

  for (int side = 0; side < (opt.allow_back ? 2 : 1); ++side) {
    const double yaw = side == 0 ? theta : Wrap(theta + kPi);
    if (RejectYaw(yaw, side, min_rad_[0], max_rad_[0], &result)) continue;
    // Fig. 8(a), the "budget": what the upper arm must span horizontally once A's shadow and
    // D (horizontal, C_new vertical) are taken off.
    const double span = (side == 0 ? rxy : -rxy) - a_r_m_ - d;
    const double v = span / b;  // sin(shoulder) = cos(elevation of B), Fig. 8(c)
    if (v > 1 || v < -1) {
      // |span| > |B| either way: the target lies beyond the upper arm's horizontal reach (a
      // level gripper can always fold closer, so there is no "too close" here).
      result.AddRejection({IkStatus::kTooFar, MakeBranch(side, true), Joint::kShoulder,
                           std::abs(span), b, /*level_gripper=*/true});
      continue;
    }
    const double q1_up = std::asin(v);          // elbow above the shoulder axis
    const double cos_q1 = std::sqrt(1 - v * v);
    for (bool up : {true, false}) {
      const IkBranch branch = MakeBranch(side, up);
      const double z = a_z_m_ + b * (up ? cos_q1 : -cos_q1) - c_new_m_;
      if (z < opt.min_height_m || z > opt.max_height_m) {
        result.AddRejection({IkStatus::kOutsideHeightWindow, branch, Joint::kShoulder, z,
                             z < opt.min_height_m ? opt.min_height_m : opt.max_height_m});
        continue;
      }
      ArmJoints q;
      q[0] = yaw;
      q[1] = up ? q1_up : Wrap(kPi - q1_up);
      q[2] = Wrap(kHalfPi - q[1]);  // level gripper: shoulder + elbow = pi/2
      q[3] = opt.wrist_roll_rad;
      if (WithinLimits(q, branch, &result)) {
        result.AddSolution({q, branch, Eigen::Vector3d(xy.x(), xy.y(), z)});
      }
    }
  }
  return result;
}

}  // namespace armplan::kinematics
