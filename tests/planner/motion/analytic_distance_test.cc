// The closed-form box distances over random poses, against brute-force minima and FCL: the
// planner's (planner/collision/internal/analytic_distance.h: segment to box, box to box, the
// overlap test) and the independent reference model's (tests/planner/motion/
// reference_geometry.h: a box link to the ground, to a box and to a vertical cylinder).
#include "planner/collision/internal/analytic_distance.h"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "tests/planner/motion/reference_geometry.h"

namespace armplan {
namespace {

using collision::analytic::OrientedBox;
using Eigen::Matrix3d;
using Eigen::Vector3d;

Matrix3d RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

OrientedBox RandomBox(std::mt19937_64& rng, double spread_m) {
  std::uniform_real_distribution<double> pos(-spread_m, spread_m), size(0.005, 0.08);
  return {Vector3d(pos(rng), pos(rng), pos(rng)), RandomRotation(rng),
          Vector3d(size(rng), size(rng), size(rng))};
}

fcl::Transform3d Tf(const Matrix3d& rot, const Vector3d& t) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = rot;
  tf.translation() = t;
  return tf;
}

// FCL's distance with its own GJK to 1e-9 m (as the collision world's clearance), 0 when the
// two touch (FCL's collide decides).
double FclDistance(const fcl::CollisionGeometryd& g1, const fcl::Transform3d& tf1,
                   const fcl::CollisionGeometryd& g2, const fcl::Transform3d& tf2) {
  fcl::CollisionRequestd creq;
  fcl::CollisionResultd cres;
  if (fcl::collide(&g1, tf1, &g2, tf2, creq, cres) > 0) return 0.0;
  fcl::DistanceRequestd req;
  req.gjk_solver_type = fcl::GST_INDEP;
  req.distance_tolerance = 1e-9;
  fcl::DistanceResultd res;
  return fcl::distance(&g1, tf1, &g2, tf2, req, res);
}

double PointBox(const Vector3d& p, const OrientedBox& b) {
  return ((b.rot.transpose() * (p - b.center)).cwiseAbs() - b.half).cwiseMax(0.0).norm();
}

// Golden-section minimum of a convex function on [lo, hi] (to 1e-12 of the interval).
template <typename F>
double Golden(double lo, double hi, const F& f) {
  constexpr double kInvPhi = 0.6180339887498949;
  double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo), f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 60; ++i) {
    if (f1 < f2) {
      hi = x2, x2 = x1, f2 = f1, x1 = hi - kInvPhi * (hi - lo), f1 = f(x1);
    } else {
      lo = x1, x1 = x2, f1 = f2, x2 = lo + kInvPhi * (hi - lo), f2 = f(x2);
    }
  }
  return std::min({f(lo), f(hi), f1, f2});
}

// The brute-force truth for a convex function over a box: nested golden-section searches (the
// minimum over the other coordinates of a convex function is convex).
template <typename F>
double BoxMinimum(const OrientedBox& b, const F& f) {
  return Golden(-b.half.x(), b.half.x(), [&](double u) {
    return Golden(-b.half.y(), b.half.y(), [&](double v) {
      return Golden(-b.half.z(), b.half.z(), [&](double w) {
        return f(b.center + u * b.rot.col(0) + v * b.rot.col(1) + w * b.rot.col(2));
      });
    });
  });
}

// A segment against a box: the truth by a golden-section search of the (convex) point-to-box
// distance along the segment. FCL's capsule of a tiny radius about it (plus that radius) never
// reads less; its GJK (GST_INDEP, 1e-9) can stop short of the minimum, here by up to 1.8 mm.
TEST(AnalyticDistanceTest, SegmentToBoxIsExact) {
  std::mt19937_64 rng(1);
  int apart = 0, touching = 0;
  for (int i = 0; i < 4000; ++i) {
    const OrientedBox box = RandomBox(rng, 0.02);
    std::uniform_real_distribution<double> pos(-0.15, 0.15), len(0.0, 0.3);
    const Vector3d a(pos(rng), pos(rng), pos(rng));
    const Matrix3d rot = RandomRotation(rng);
    const double l = i % 50 == 0 ? 0.0 : len(rng);  // some degenerate segments
    const Vector3d b = a + l * rot.col(2);
    const double ours = collision::analytic::SegmentBoxDistance(a, b, box);
    const double truth = Golden(0, 1, [&](double t) { return PointBox(a + t * (b - a), box); });
    EXPECT_NEAR(ours, truth, 1e-9) << "pose " << i;
    constexpr double kR = 1e-4;
    const fcl::Capsuled capsule(kR, std::max(l, 1e-9));
    const fcl::Boxd fbox(2 * box.half);
    const double fcl = FclDistance(capsule, Tf(rot, 0.5 * (a + b)), fbox, Tf(box.rot, box.center));
    if (fcl > 0) {
      ++apart;
      EXPECT_LE(ours, fcl + kR + 1e-9) << "pose " << i;
    } else {
      ++touching;
      EXPECT_LE(ours, kR + 1e-6) << "pose " << i;
    }
  }
  EXPECT_GT(apart, 1000);
  EXPECT_GT(touching, 200);
}

// Two boxes: the overlap test agrees with FCL's collide (its box-box test is exact), the distance
// with the brute-force minimum over one box of the distance to the other; FCL's GJK distance is
// never less (it can stop short of the minimum, by over 1 mm here).
TEST(AnalyticDistanceTest, BoxToBoxIsExactAndOverlapMatchesFcl) {
  std::mt19937_64 rng(2);
  int apart = 0, overlapping = 0;
  for (int i = 0; i < 4000; ++i) {
    const OrientedBox a = RandomBox(rng, 0.1), b = RandomBox(rng, 0.1);
    const fcl::Boxd fa(2 * a.half), fb(2 * b.half);
    const fcl::Transform3d ta = Tf(a.rot, a.center), tb = Tf(b.rot, b.center);
    fcl::CollisionRequestd creq;
    fcl::CollisionResultd cres;
    const bool fcl_hit = fcl::collide(&fa, ta, &fb, tb, creq, cres) > 0;
    const double ours = collision::analytic::BoxBoxDistance(a, b);
    if (fcl_hit) {
      ++overlapping;
      EXPECT_TRUE(collision::analytic::BoxesOverlap(a, b)) << "pose " << i;
      EXPECT_EQ(ours, 0.0) << "pose " << i;
      continue;
    }
    ++apart;
    const double fcl = FclDistance(fa, ta, fb, tb);
    if (fcl > 1e-6) {  // boxes within a micrometre may be called either way
      EXPECT_FALSE(collision::analytic::BoxesOverlap(a, b)) << "pose " << i;
    }
    EXPECT_LE(ours, fcl + 1e-9) << "pose " << i;
    if (i % 4 == 0) {
      const double truth = BoxMinimum(a, [&](const Vector3d& p) { return PointBox(p, b); });
      EXPECT_NEAR(ours, truth, 1e-6) << "pose " << i;
    }
  }
  EXPECT_GT(apart, 1000);
  EXPECT_GT(overlapping, 500);
}

// The reference model's box-link distances (its own code, not the planner's) against the
// brute-force minimum and FCL.
TEST(AnalyticDistanceTest, ReferenceBoxLinkDistancesAreExact) {
  using Shape = testing::ReferenceGeometry::Shape;
  std::mt19937_64 rng(3);
  int apart = 0;
  for (int i = 0; i < 3000; ++i) {
    const OrientedBox box = RandomBox(rng, 0.1);
    testing::RefSegment link;
    link.is_box = true;
    link.rot = box.rot;
    link.half = box.half;
    link.a = box.center - box.half.z() * box.rot.col(2);
    link.b = box.center + box.half.z() * box.rot.col(2);
    const fcl::Boxd flink(2 * box.half);
    const fcl::Transform3d tl = Tf(box.rot, box.center);
    Shape s;
    double fcl = 0;
    std::uniform_real_distribution<double> pos(-0.1, 0.1), size(0.005, 0.08);
    switch (i % 3) {
      case 0: {  // ground: the lowest corner
        s.kind = Shape::Kind::kPlane;
        s.z0 = pos(rng);
        double lo = 1e9;
        for (const Vector3d& c : collision::analytic::BoxCorners(box)) lo = std::min(lo, c.z());
        fcl = lo - s.z0;
        break;
      }
      case 1: {
        s.kind = Shape::Kind::kBox;
        s.center = Vector3d(pos(rng), pos(rng), pos(rng));
        s.rot = Eigen::AngleAxisd(pos(rng) * 30, Vector3d::UnitZ()).toRotationMatrix();
        s.half = Vector3d(size(rng), size(rng), size(rng));
        fcl = FclDistance(flink, tl, fcl::Boxd(2 * s.half), Tf(s.rot, s.center));
        break;
      }
      default: {
        s.kind = Shape::Kind::kCylinder;
        s.cx = pos(rng), s.cy = pos(rng), s.z0 = pos(rng);
        s.z1 = s.z0 + 2 * size(rng);
        s.radius = size(rng);
        fcl = FclDistance(flink, tl, fcl::Cylinderd(s.radius, s.z1 - s.z0),
                          Tf(Matrix3d::Identity(), Vector3d(s.cx, s.cy, 0.5 * (s.z0 + s.z1))));
      }
    }
    const double ref = testing::ReferenceGeometry::BoxToShape(link, s);
    if (s.kind == Shape::Kind::kPlane) {
      EXPECT_NEAR(ref, fcl, 1e-12) << "pose " << i;
      continue;
    }
    if (fcl <= 0) {
      EXPECT_LE(ref, 1e-6) << "pose " << i << " kind " << i % 3;
      continue;
    }
    ++apart;
    EXPECT_LE(ref, fcl + 1e-9) << "pose " << i << " kind " << i % 3;
    if (i % 4 == 0) {
      const double truth = BoxMinimum(box, [&](const Vector3d& p) { return s.Distance(p); });
      EXPECT_NEAR(ref, truth, 1e-6) << "pose " << i << " kind " << i % 3;
    }
  }
  EXPECT_GT(apart, 1000);
}

}  // namespace
}  // namespace armplan
