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

struct RefSegment {
  Eigen::Vector3d a, b;
  double radius;
};

//! The reference model: padded (as the planner checks) or real (radius only, no padding).
class ReferenceGeometry {
 public:
  ReferenceGeometry(const ArmModel& model, const collision::Scene& scene, double jaw_m, bool padded)
      : model_(model), kin_(model), scene_(scene), jaw_m_(jaw_m), padded_(padded) {
    shapes_ = Shapes();
  }

  //! Link segments (upper arm, forearm, palm, two fingers) with their radii.
  std::vector<RefSegment> Segments(const ArmJoints& q) const {
    const CollisionGeometry& c = model_.collision;
    const GripperGeometry& g = model_.geometry.gripper;
    const double d = model_.GripperReachFromJawOpening(jaw_m_);
    const kinematics::LinkFrames f = kin_.Frames(q, d);
    const Eigen::Vector3d x = f.gripper.linear().col(0), z = f.gripper.linear().col(2);
    const Eigen::Vector3d wrist = f.gripper.translation();
    const Eigen::Vector3d palm_end = wrist + g.palm_reach_m * z;
    auto pad = [&](double p) { return padded_ ? p : 0.0; };
    std::vector<RefSegment> s = {
        {f.upper_arm.translation(), f.forearm.translation(),
         c.upper_arm.radius_m + pad(c.upper_arm.padding_m)},
        {f.forearm.translation(), wrist, c.forearm.radius_m + pad(c.forearm.padding_m)},
        {wrist, palm_end, c.palm.radius_m + pad(c.palm.padding_m)}};
    // Finger: lateral offset w/2 at its centre (seed Fig. 6), so its direction follows the jaw.
    const double lateral = 0.5 * jaw_m_ - g.pivot_offset_m;
    const double forward = std::sqrt(g.finger_length_m * g.finger_length_m - lateral * lateral);
    for (double sign : {1.0, -1.0}) {
      const Eigen::Vector3d pivot = palm_end + sign * g.pivot_offset_m * x;
      const Eigen::Vector3d dir = (forward * z + sign * lateral * x) / g.finger_length_m;
      s.push_back({pivot, pivot + (g.finger_length_m + c.finger_tip_beyond_center_m) * dir,
                   0.5 * g.finger_width_m + pad(c.finger_padding_m)});
    }
    return s;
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
      for (const auto& f : shapes) {
        if (f(mid) - 0.5 * len - s.radius < skip_beyond_m) near.push_back(&f);
      }
      bool self_near = false;
      for (std::size_t j = 3; k == 0 && j < segs.size(); ++j) {
        const double lj = (segs[j].b - segs[j].a).norm();
        const double gap = (0.5 * (segs[j].a + segs[j].b) - mid).norm() - 0.5 * (len + lj) -
                           s.radius - segs[j].radius;
        self_near = self_near || gap < skip_beyond_m;
      }
      const int n = std::max(1, static_cast<int>(std::ceil(len / 0.001)));
      for (int i = 0; i <= n; ++i) {
        const Eigen::Vector3d p = s.a + (s.b - s.a) * (static_cast<double>(i) / n);
        for (const auto* f : near) m = std::min(m, (*f)(p)-s.radius);
        if (k == 0 && self_near) {  // upper arm against the fingers (the palm passes beside it)
          for (std::size_t j = 3; j < segs.size(); ++j) {
            m = std::min(m, PointSegment(p, segs[j].a, segs[j].b) - s.radius - segs[j].radius);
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
        m = std::min(m, minimum([&](double t) { return shape(at(t)); }) - s.radius);
      }
      for (std::size_t j = 3; k == 0 && j < segs.size(); ++j) {
        m = std::min(m,
                     minimum([&](double t) { return PointSegment(at(t), segs[j].a, segs[j].b); }) -
                         s.radius - segs[j].radius);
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
