// An independent collision check for tests: the arm as points sampled every 1 mm along each
// link axis, the held object as points on its surface, plain point-to-shape distances, and for
// the gripper's boxes exact box-to-shape distances in closed form (plane: the lowest corner;
// box: the nearest of the 24 edges, each a piecewise-quadratic segment-to-box distance;
// vertical cylinder: a golden-section search over the box's heights of the 2-D distance to the
// box's horizontal slice). It shares nothing with planner/collision but the forward kinematics
// (tested on its own).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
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

  //! A world body: the ground plane z = z0, a box (centre, axes the columns of rot, half
  //! extents, padding included) or a vertical cylinder (axis at (cx, cy), z in [z0, z1], radius).
  struct Shape {
    enum class Kind { kPlane, kBox, kCylinder } kind = Kind::kPlane;
    Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    double cx = 0, cy = 0, z0 = 0, z1 = 0, radius = 0;

    //! Distance from a point (0 inside; below the ground plane negative).
    double Distance(const Eigen::Vector3d& p) const {
      switch (kind) {
        case Kind::kPlane:
          return p.z() - z0;
        case Kind::kBox:
          return ((rot.transpose() * (p - center)).cwiseAbs() - half).cwiseMax(0.0).norm();
        case Kind::kCylinder: {
          const double dr = std::max(0.0, std::hypot(p.x() - cx, p.y() - cy) - radius);
          const double dz = std::max({0.0, z0 - p.z(), p.z() - z1});
          return std::hypot(dr, dz);
        }
      }
      return std::numeric_limits<double>::infinity();
    }
  };

  //! Exact distance from the segment a-b to a box (centre c, axes rot, half extents h): the
  //! squared distance along the segment is a sum of per-axis terms max(0, |x_i(t)| - h_i)^2,
  //! quadratic between the (at most six) parameters where a coordinate crosses a face plane,
  //! so its minimum is the least of the pieces' clamped vertex values.
  static double SegmentBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           const Eigen::Vector3d& c, const Eigen::Matrix3d& rot,
                           const Eigen::Vector3d& h) {
    const Eigen::Vector3d p0 = rot.transpose() * (a - c), d = rot.transpose() * (b - a);
    auto sq = [&](double t) {
      return ((p0 + t * d).cwiseAbs() - h).cwiseMax(0.0).squaredNorm();
    };
    std::array<double, 8> cuts{};
    int n = 0;
    cuts[n++] = 0;
    cuts[n++] = 1;
    for (int i = 0; i < 3; ++i) {
      if (d[i] == 0) continue;
      for (double face : {-h[i], h[i]}) {
        const double t = (face - p0[i]) / d[i];
        if (t > 0 && t < 1) {  // kept in order (insertion)
          int j = n++;
          for (; j > 0 && cuts[j - 1] > t; --j) cuts[j] = cuts[j - 1];
          cuts[j] = t;
        }
      }
    }
    double best = std::min(sq(0), sq(1));
    for (int k = 0; k + 1 < n; ++k) {
      const double lo = cuts[k], hi = cuts[k + 1];
      if (hi - lo <= 0) continue;
      const double mid = 0.5 * (lo + hi);
      double qa = 0, qb = 0;  // the piece's quadratic qa t^2 + qb t + ...
      for (int i = 0; i < 3; ++i) {
        const double x = p0[i] + mid * d[i];
        if (x > h[i] || x < -h[i]) {
          const double off = p0[i] - (x > h[i] ? h[i] : -h[i]);
          qa += d[i] * d[i];
          qb += 2 * off * d[i];
        }
      }
      if (qa > 0) best = std::min(best, sq(std::clamp(-qb / (2 * qa), lo, hi)));
    }
    return std::sqrt(best);
  }

  //! The 8 corners of a box link, and its 12 edges as corner index pairs.
  static std::array<Eigen::Vector3d, 8> Corners(const Eigen::Vector3d& c, const Eigen::Matrix3d& rot,
                                                const Eigen::Vector3d& h) {
    std::array<Eigen::Vector3d, 8> out;
    for (int i = 0; i < 8; ++i) {
      out[i] = c + rot * Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                         (i & 4) ? h.z() : -h.z());
    }
    return out;
  }
  static constexpr std::array<std::array<int, 2>, 12> kEdges = {
      {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3}, {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}}};

  //! Exact distance from a box link to a world body (0 touching; the ground's negative below).
  //! Two convex polytopes' nearest points (or, when they overlap, a vertex of their
  //! intersection) can be taken on an edge of one of them, so box to box is the nearest of the
  //! 24 edges to the other box. For a vertical cylinder the nearest distance at height z is
  //! hypot(2-D distance from the axis to the box's slice at z less the radius, the height gap),
  //! convex in z: golden-section search over the box's heights.
  static double BoxToShape(const RefSegment& s, const Shape& w) {
    const Eigen::Vector3d c = 0.5 * (s.a + s.b);
    const std::array<Eigen::Vector3d, 8> k = Corners(c, s.rot, s.half);
    switch (w.kind) {
      case Shape::Kind::kPlane: {
        double lo = std::numeric_limits<double>::infinity();
        for (const Eigen::Vector3d& p : k) lo = std::min(lo, p.z());
        return lo - w.z0;
      }
      case Shape::Kind::kBox: {
        double d = std::numeric_limits<double>::infinity();
        const std::array<Eigen::Vector3d, 8> kw = Corners(w.center, w.rot, w.half);
        for (const auto& e : kEdges) {
          d = std::min(d, SegmentBox(k[e[0]], k[e[1]], w.center, w.rot, w.half));
          d = std::min(d, SegmentBox(kw[e[0]], kw[e[1]], c, s.rot, s.half));
        }
        return d;
      }
      case Shape::Kind::kCylinder:
        break;
    }
    double z_lo = k[0].z(), z_hi = k[0].z();
    for (const Eigen::Vector3d& p : k) z_lo = std::min(z_lo, p.z()), z_hi = std::max(z_hi, p.z());
    auto at = [&](double z) {
      // The slice's vertices: where the edges cross height z (edge ends included).
      std::array<Eigen::Vector2d, 24> v;
      int n = 0;
      for (const auto& e : kEdges) {
        const Eigen::Vector3d& p = k[e[0]];
        const Eigen::Vector3d& q = k[e[1]];
        const double dz = q.z() - p.z();
        if (std::abs(dz) < 1e-15) {
          if (std::abs(p.z() - z) < 1e-15) v[n++] = p.head<2>(), v[n++] = q.head<2>();
          continue;
        }
        const double t = (z - p.z()) / dz;
        if (t >= 0 && t <= 1) v[n++] = (p + t * (q - p)).head<2>();
      }
      const double gap_z = std::max({0.0, w.z0 - z, z - w.z1});
      if (n == 0) return std::numeric_limits<double>::infinity();
      const double r2 = Polygon2dDistance(Eigen::Vector2d(w.cx, w.cy), v.data(), n);
      return std::hypot(std::max(0.0, r2 - w.radius), gap_z);
    };
    constexpr double kInvPhi = 0.6180339887498949;
    double lo = z_lo, hi = z_hi;
    double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
    double f1 = at(x1), f2 = at(x2);
    for (int i = 0; i < 60; ++i) {
      if (f1 < f2) {
        hi = x2, x2 = x1, f2 = f1, x1 = hi - kInvPhi * (hi - lo), f1 = at(x1);
      } else {
        lo = x1, x1 = x2, f1 = f2, x2 = lo + kInvPhi * (hi - lo), f2 = at(x2);
      }
    }
    return std::min({at(z_lo), at(z_hi), f1, f2});
  }

  //! 2-D distance from a point to the convex hull of n points (0 inside).
  static double Polygon2dDistance(const Eigen::Vector2d& p, Eigen::Vector2d* v, int n) {
    std::sort(v, v + n, [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
    });
    auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
    };
    // Andrew's monotone chain, counter-clockwise.
    std::array<Eigen::Vector2d, 50> hull;
    int m = 0;
    for (int i = 0; i < n; ++i) {
      while (m >= 2 && cross(hull[m - 2], hull[m - 1], v[i]) <= 0) --m;
      hull[m++] = v[i];
    }
    for (int i = n - 2, lower = m + 1; i >= 0; --i) {
      while (m >= lower && cross(hull[m - 2], hull[m - 1], v[i]) <= 0) --m;
      hull[m++] = v[i];
    }
    if (m > 1) --m;  // the last point repeats the first
    auto seg = [](const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      const Eigen::Vector2d ab = b - a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      return (a + t * ab - q).norm();
    };
    if (m == 1) return (hull[0] - p).norm();
    bool inside = m >= 3;
    double d = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector2d& a = hull[i];
      const Eigen::Vector2d& b = hull[(i + 1) % m];
      if (cross(a, b, p) < 0) inside = false;
      d = std::min(d, seg(p, a, b));
    }
    return inside ? 0.0 : d;
  }

  //! Smallest (distance - radius) over every checked pair [m]; negative means collision.
  //! Distances are 1-Lipschitz, so a shape farther than half a link plus a margin from the
  //! link's midpoint is skipped for that link without changing the answer below that margin.
  double Margin(const ArmJoints& q,
                double skip_beyond_m = std::numeric_limits<double>::infinity()) const {
    const std::vector<RefSegment> segs = Segments(q);
    double m = std::numeric_limits<double>::infinity();
    std::vector<const Shape*> near;
    for (std::size_t k = 0; k < segs.size(); ++k) {
      const RefSegment& s = segs[k];
      const double len = (s.b - s.a).norm();
      const Eigen::Vector3d mid = 0.5 * (s.a + s.b);
      near.clear();
      const double reach = s.is_box ? s.half.norm() : 0.5 * len + s.radius;
      for (const Shape& f : shapes_) {
        if (f.Distance(mid) - reach < skip_beyond_m) near.push_back(&f);
      }
      if (s.is_box) {  // a touching box reads -1 mm, as a touching held object
        for (const Shape* f : near) {
          if (f->Distance(mid) - reach >= m) continue;  // 1-Lipschitz: cannot come nearer than m
          const double d = BoxToShape(s, *f);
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
        for (const Shape* f : near) m = std::min(m, f->Distance(p) - s.radius);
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
    for (const Shape& f : shapes_) {
      if (f.Distance(centre) - bound < skip_beyond_m) near.push_back(&f);
    }
    for (const Eigen::Vector3d& p : held) {
      double d = std::numeric_limits<double>::infinity();
      for (const Shape* f : near) d = std::min(d, f->Distance(p));
      m = std::min(m, d <= 0 ? -0.001 : d);
      m = std::min(m, PointSegment(p, segs[0].a, segs[0].b) - segs[0].radius);
    }
    return m;
  }

  //! The exact smallest (distance - radius) over every pair of a link and a world body, and of
  //! the upper arm and a finger [m], without the held object: a point's distance to a convex
  //! body is convex along a segment, so a ternary search per capsule pair finds its minimum to
  //! 1e-9; box links use BoxToShape.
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
      for (const Shape& shape : shapes_) {
        if (s.is_box && shape.Distance(0.5 * (s.a + s.b)) - s.half.norm() >= m) continue;
        m = std::min(m, s.is_box ? BoxToShape(s, shape)
                                 : minimum([&](double t) { return shape.Distance(at(t)); }) -
                                       s.radius);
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
    for (const Shape& f : shapes_) d = std::min(d, f.Distance(p));
    return d;
  }

  //! One shape per world body: the ground, the vehicle's boxes, the scene's cylinders and boxes.
  std::vector<Shape> Shapes() const {
    std::vector<Shape> out;
    const CollisionGeometry& c = model_.collision;
    Shape ground;
    ground.z0 = c.ground_z_m;
    out.push_back(ground);
    for (const AlignedBoxSpec* b : {&c.chassis, &c.lidar_housing}) {
      collision::BoxObstacle box;
      box.center_m = {0.5 * (b->x_min_m + b->x_max_m), 0.5 * (b->y_min_m + b->y_max_m),
                      0.5 * (b->z_min_m + b->z_max_m)};
      box.size_m = {b->x_max_m - b->x_min_m, b->y_max_m - b->y_min_m, b->z_max_m - b->z_min_m};
      box.padding_m = b->padding_m;
      out.push_back(BoxShape(box));
    }
    for (const collision::CylinderObstacle& cyl : scene_.cylinders) {
      const double pad = padded_ ? cyl.padding_m : 0.0;
      Shape s;
      s.kind = Shape::Kind::kCylinder;
      s.cx = cyl.x_m;
      s.cy = cyl.y_m;
      s.z0 = cyl.z_min_m - pad;
      s.z1 = cyl.z_max_m + pad;
      s.radius = cyl.radius_m + pad;
      out.push_back(s);
    }
    for (const collision::BoxObstacle& b : scene_.boxes) out.push_back(BoxShape(b));
    return out;
  }

 private:
  Shape BoxShape(const collision::BoxObstacle& b) const {
    Shape s;
    s.kind = Shape::Kind::kBox;
    s.rot = Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    s.center = b.center_m;
    s.half = 0.5 * b.size_m + Eigen::Vector3d::Constant(padded_ ? b.padding_m : 0.0);
    return s;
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
  std::vector<Shape> shapes_;
};

}  // namespace armplan::testing
