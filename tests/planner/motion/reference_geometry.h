// An independent collision check for tests: the arm as points sampled every 1 mm along each
// link axis, the held object as points on its surface, and plain point-to-shape distances. It
// shares nothing with planner/collision but the forward kinematics (tested on its own).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <vector>

#include "planner/collision/collision_world.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"

namespace armplan::testing {

//! A link: a capsule (radius about the segment a-b), or for the palm and the paddles a box
//! whose centre is the segment's midpoint, axes the columns of rot (z along a-b), half extents
//! half (padding included when padded).
struct RefSegment {
  Eigen::Vector3d a, b;
  double radius;
  bool is_box = false;
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
};

//! The reference model: padded (as the planner checks) or real (radius only, no padding).
class ReferenceGeometry {
 public:
  ReferenceGeometry(const ArmModel& model, const collision::Scene& scene, double jaw_m, bool padded)
      : model_(model), kin_(model), scene_(scene), jaw_m_(jaw_m), padded_(padded) {
    shapes_ = Shapes();
  }

  //! Links (upper arm, forearm, palm, two fingers): capsules, and the gripper's boxes as the
  //! config describes them (geometry.gripper: the palm from the wrist centre to the pivot line,
  //! each paddle from its pivot past its centre), each padded on every face.
  std::vector<RefSegment> Segments(const ArmJoints& q) const {
    const CollisionGeometry& c = model_.collision;
    const GripperGeometry& g = model_.geometry.gripper;
    const double d = model_.GripperReachFromJawOpening(jaw_m_);
    const kinematics::LinkFrames f = kin_.Frames(q, d);
    const Eigen::Matrix3d rg = f.gripper.linear();
    const Eigen::Vector3d x = rg.col(0), y = rg.col(1), z = rg.col(2);
    const Eigen::Vector3d wrist = f.gripper.translation();
    const Eigen::Vector3d palm_end = wrist + g.palm_reach_m * z;
    auto pad = [&](double p) { return padded_ ? p : 0.0; };
    std::vector<RefSegment> s = {
        {f.upper_arm.translation(), f.forearm.translation(),
         c.upper_arm.radius_m + pad(c.upper_arm.padding_m)},
        {f.forearm.translation(), wrist, c.forearm.radius_m + pad(c.forearm.padding_m)}};
    RefSegment palm{wrist, palm_end, 0, true, rg,
                    Eigen::Vector3d(g.palm_half_width_m, g.palm_half_depth_m, 0.5 * g.palm_reach_m) +
                        Eigen::Vector3d::Constant(pad(c.palm_padding_m))};
    s.push_back(palm);
    // Finger: lateral offset w/2 at its centre (seed Fig. 6), so its direction follows the jaw.
    const double lateral = 0.5 * jaw_m_ - g.pivot_offset_m;
    const double forward = std::sqrt(g.finger_length_m * g.finger_length_m - lateral * lateral);
    const double reach = g.finger_length_m + g.finger_tip_beyond_center_m;
    for (double sign : {1.0, -1.0}) {
      const Eigen::Vector3d pivot = palm_end + sign * g.pivot_offset_m * x;
      const Eigen::Vector3d dir = (forward * z + sign * lateral * x) / g.finger_length_m;
      Eigen::Matrix3d rot;
      rot.col(2) = dir;
      rot.col(1) = y;
      rot.col(0) = y.cross(dir);
      s.push_back({pivot, pivot + reach * dir, 0, true, rot,
                   Eigen::Vector3d(0.5 * g.finger_width_m, 0.5 * g.paddle_depth_m, 0.5 * reach) +
                       Eigen::Vector3d::Constant(pad(c.finger_padding_m))});
    }
    return s;
  }

  //! Distance from a point to a box link (0 inside).
  static double PointBox(const Eigen::Vector3d& p, const RefSegment& s) {
    const Eigen::Vector3d local = s.rot.transpose() * (p - 0.5 * (s.a + s.b));
    return (local.cwiseAbs() - s.half).cwiseMax(0.0).norm();
  }

  //! Minimum of a convex function over a box link, by nested golden-section searches (to about
  //! 1e-6 of each extent; the minimum of a convex function over the other coordinates is convex).
  static double BoxMinimum(const RefSegment& s, const std::function<double(const Eigen::Vector3d&)>& f) {
    const Eigen::Vector3d c = 0.5 * (s.a + s.b);
    auto golden = [](double lo, double hi, const std::function<double(double)>& g) {
      constexpr double kInvPhi = 0.6180339887498949;
      double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
      double f1 = g(x1), f2 = g(x2);
      for (int i = 0; i < 30; ++i) {
        if (f1 < f2) {
          hi = x2, x2 = x1, f2 = f1, x1 = hi - kInvPhi * (hi - lo), f1 = g(x1);
        } else {
          lo = x1, x1 = x2, f1 = f2, x2 = lo + kInvPhi * (hi - lo), f2 = g(x2);
        }
      }
      return std::min({g(lo), g(hi), f1, f2});
    };
    return golden(-s.half.x(), s.half.x(), [&](double u) {
      return golden(-s.half.y(), s.half.y(), [&](double v) {
        return golden(-s.half.z(), s.half.z(), [&](double w) {
          return f(c + u * s.rot.col(0) + v * s.rot.col(1) + w * s.rot.col(2));
        });
      });
    });
  }

  //! Smallest (distance - radius) over every checked pair [m]; negative means collision.
  //! Distances are 1-Lipschitz, so a shape farther than half a link plus a margin from the
  //! link's midpoint is skipped for that link without changing the answer below that margin.
  double Margin(const ArmJoints& q,
                double skip_beyond_m = std::numeric_limits<double>::infinity()) const {
    const std::vector<RefSegment> segs = Segments(q);
    double m = std::numeric_limits<double>::infinity();
    const auto& shapes = shapes_;
    std::vector<const std::function<double(const Eigen::Vector3d&)>*> near;
    for (std::size_t k = 0; k < segs.size(); ++k) {
      const RefSegment& s = segs[k];
      const double len = (s.b - s.a).norm();
      const Eigen::Vector3d mid = 0.5 * (s.a + s.b);
      near.clear();
      const double reach = s.is_box ? s.half.norm() : 0.5 * len + s.radius;
      for (const auto& f : shapes) {
        if (f(mid) - reach < skip_beyond_m) near.push_back(&f);
      }
      if (s.is_box) {  // a touching box reads -1 mm, as a touching held object
        for (const auto* f : near) {
          if ((*f)(mid) - reach >= m) continue;  // 1-Lipschitz: cannot come nearer than m
          const double d = BoxMinimum(s, *f);
          m = std::min(m, d <= 0 ? -0.001 : d);
        }
        continue;
      }
      bool self_near = false;
      for (std::size_t j = 3; k == 0 && j < segs.size(); ++j) {
        const double lj = (segs[j].b - segs[j].a).norm();
        const double gap = (0.5 * (segs[j].a + segs[j].b) - mid).norm() - 0.5 * len - s.radius -
                           (segs[j].is_box ? segs[j].half.norm() : 0.5 * lj + segs[j].radius);
        self_near = self_near || gap < skip_beyond_m;
      }
      const int n = std::max(1, static_cast<int>(std::ceil(len / 0.001)));
      for (int i = 0; i <= n; ++i) {
        const Eigen::Vector3d p = s.a + (s.b - s.a) * (static_cast<double>(i) / n);
        for (const auto* f : near) m = std::min(m, (*f)(p)-s.radius);
        if (k == 0 && self_near) {  // upper arm against the fingers (the palm passes beside it)
          for (std::size_t j = 3; j < segs.size(); ++j) {
            m = std::min(m, SelfDistance(p, segs[j]) - s.radius);
          }
        }
      }
    }
    const std::vector<Eigen::Vector3d> held = HeldSurface(q);
    if (held.empty()) return m;
    // Bounding sphere of the held object for the same skip.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : held) centre += p;
    centre /= static_cast<double>(held.size());
    double bound = 0;
    for (const Eigen::Vector3d& p : held) bound = std::max(bound, (p - centre).norm());
    near.clear();
    for (const auto& f : shapes) {
      if (f(centre) - bound < skip_beyond_m) near.push_back(&f);
    }
    for (const Eigen::Vector3d& p : held) {
      double d = std::numeric_limits<double>::infinity();
      for (const auto* f : near) d = std::min(d, (*f)(p));
      m = std::min(m, d <= 0 ? -0.001 : d);
      m = std::min(m, PointSegment(p, segs[0].a, segs[0].b) - segs[0].radius);
    }
    return m;
  }

  //! The exact smallest (distance - radius) over every pair of a link and a world body, and of
  //! the upper arm and a finger [m], without the held object: a point's distance to a convex
  //! body is convex along a segment, so a ternary search per pair finds its minimum to 1e-9.
  double ExactLinkMargin(const ArmJoints& q) const {
    const std::vector<RefSegment> segs = Segments(q);
    auto minimum = [](const std::function<double(double)>& f) {
      double lo = 0, hi = 1;
      for (int i = 0; i < 100 && hi - lo > 1e-12; ++i) {
        const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
        if (f(m1) < f(m2)) {
          hi = m2;
        } else {
          lo = m1;
        }
      }
      return std::min({f(0), f(1), f(0.5 * (lo + hi))});
    };
    double m = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < segs.size(); ++k) {
      const RefSegment& s = segs[k];
      auto at = [&s](double t) -> Eigen::Vector3d { return s.a + t * (s.b - s.a); };
      for (const auto& shape : shapes_) {
        if (s.is_box && shape(0.5 * (s.a + s.b)) - s.half.norm() >= m) continue;  // 1-Lipschitz
        m = std::min(m, s.is_box ? BoxMinimum(s, shape)
                                 : minimum([&](double t) { return shape(at(t)); }) - s.radius);
      }
      for (std::size_t j = 3; k == 0 && j < segs.size(); ++j) {
        m = std::min(m, minimum([&](double t) { return SelfDistance(at(t), segs[j]); }) - s.radius);
      }
    }
    return m;
  }

  //! Distance from a point to the nearest world body (ground, vehicle, obstacles); 0 inside.
  double WorldDistance(const Eigen::Vector3d& p) const {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& f : shapes_) d = std::min(d, f(p));
    return d;
  }

  //! One distance function per world body.
  std::vector<std::function<double(const Eigen::Vector3d&)>> Shapes() const {
    std::vector<std::function<double(const Eigen::Vector3d&)>> out;
    const CollisionGeometry& c = model_.collision;
    const double ground = c.ground_z_m;
    out.push_back([ground](const Eigen::Vector3d& p) { return p.z() - ground; });
    for (const AlignedBoxSpec* b : {&c.chassis, &c.lidar_housing}) {
      collision::BoxObstacle box;
      box.center_m = {0.5 * (b->x_min_m + b->x_max_m), 0.5 * (b->y_min_m + b->y_max_m),
                      0.5 * (b->z_min_m + b->z_max_m)};
      box.size_m = {b->x_max_m - b->x_min_m, b->y_max_m - b->y_min_m, b->z_max_m - b->z_min_m};
      box.padding_m = b->padding_m;
      out.push_back([this, box](const Eigen::Vector3d& p) { return BoxDistance(p, box); });
    }
    for (const collision::CylinderObstacle& cyl : scene_.cylinders) {
      const double pad = padded_ ? cyl.padding_m : 0.0;
      out.push_back([cyl, pad](const Eigen::Vector3d& p) {
        const double dr =
            std::max(0.0, std::hypot(p.x() - cyl.x_m, p.y() - cyl.y_m) - cyl.radius_m - pad);
        const double dz = std::max({0.0, cyl.z_min_m - pad - p.z(), p.z() - cyl.z_max_m - pad});
        return std::hypot(dr, dz);
      });
    }
    for (const collision::BoxObstacle& b : scene_.boxes) {
      out.push_back([this, b](const Eigen::Vector3d& p) { return BoxDistance(p, b); });
    }
    return out;
  }

 private:
  double BoxDistance(const Eigen::Vector3d& p, const collision::BoxObstacle& b) const {
    const Eigen::Matrix3d rot =
        Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d local = rot.transpose() * (p - b.center_m);
    const Eigen::Vector3d half =
        0.5 * b.size_m + Eigen::Vector3d::Constant(padded_ ? b.padding_m : 0.0);
    return (local.cwiseAbs() - half).cwiseMax(0.0).norm();
  }

  // Distance from a point on the upper arm's axis to a finger (box or capsule), less nothing
  // of the upper arm's radius.
  static double SelfDistance(const Eigen::Vector3d& p, const RefSegment& finger) {
    return finger.is_box ? PointBox(p, finger) : PointSegment(p, finger.a, finger.b) - finger.radius;
  }

  static double PointSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b) {
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (a + t * ab - p).norm();
  }

  // Points on the held cylinder's surface, about 3 mm apart.
  std::vector<Eigen::Vector3d> HeldSurface(const ArmJoints& q) const {
    std::vector<Eigen::Vector3d> pts;
    if (!scene_.attached) return pts;
    const collision::AttachedCylinder& a = *scene_.attached;
    const double r = a.radius_m + (padded_ ? a.padding_m : 0.0);
    const double h = 0.5 * a.height_m + (padded_ ? a.padding_m : 0.0);
    const kinematics::LinkFrames f = kin_.Frames(q, model_.GripperReachFromJawOpening(jaw_m_));
    const Eigen::Vector3d c = f.tool.translation(), ax = f.tool.linear().col(1),
                          u = f.tool.linear().col(0), v = f.tool.linear().col(2);
    const int na = std::max(8, static_cast<int>(2 * std::numbers::pi * r / 0.003));
    const int nh = std::max(2, static_cast<int>(2 * h / 0.003));
    for (int i = 0; i < na; ++i) {
      const double t = 2 * std::numbers::pi * i / na;
      const Eigen::Vector3d radial = std::cos(t) * u + std::sin(t) * v;
      for (int j = 0; j <= nh; ++j) pts.push_back(c + (-h + 2 * h * j / nh) * ax + r * radial);
      for (int j = 0; j <= 5; ++j) {  // end caps
        pts.push_back(c + h * ax + r * j / 5.0 * radial);
        pts.push_back(c - h * ax + r * j / 5.0 * radial);
      }
    }
    return pts;
  }

  ArmModel model_;
  kinematics::ArmKinematics kin_;
  collision::Scene scene_;
  double jaw_m_;
  bool padded_;
  std::vector<std::function<double(const Eigen::Vector3d&)>> shapes_;
};

}  // namespace armplan::testing
