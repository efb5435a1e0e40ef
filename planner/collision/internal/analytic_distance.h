// Closed-form narrow phase for the pairs that involve a box (docs/MOTION.md "Collision model"):
// the exact distance from a segment to an oriented box (capsules against boxes: the upper arm
// and forearm against the vehicle and scene boxes, the upper arm against the paddles; box links'
// bounding capsules for the optimiser's clearance), the exact distance between two boxes (the
// nearest of their 24 edges to the other box) and the separating-axis overlap test of two boxes.
// FCL's GJK on the same pairs is several times slower; tests/planner/motion/
// analytic_distance_test.cc compares every function with FCL over random poses.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace armplan::collision::analytic {

//! An oriented box: centre, rotation (columns: the box axes in the base frame), half extents.
struct OrientedBox {
  Eigen::Vector3d center;
  Eigen::Matrix3d rot;
  Eigen::Vector3d half;
};

//! Squared distance from the segment p0 + t d, t in [0, 1], to the axis-aligned box [-h, h]
//! (coordinates in the box frame). Along the segment each axis adds max(0, |x_i(t)| - h_i)^2, a
//! quadratic between the parameters where x_i crosses -h_i or h_i: the minimum is the least
//! clamped vertex of the (at most seven) quadratic pieces.
inline double SegmentBoxSquaredDistanceLocal(const Eigen::Vector3d& p0, const Eigen::Vector3d& d,
                                             const Eigen::Vector3d& h) {
  auto at = [&](double t) {
    double s = 0;
    for (int i = 0; i < 3; ++i) {
      const double e = std::abs(p0[i] + t * d[i]) - h[i];
      if (e > 0) s += e * e;
    }
    return s;
  };
  // Break points in (0, 1), kept sorted by insertion; 0 and 1 bracket them.
  std::array<double, 8> cut{};
  int n = 0;
  cut[n++] = 0.0;
  cut[n++] = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) continue;
    const double inv = 1.0 / d[i];
    for (const double face : {-h[i], h[i]}) {
      const double t = (face - p0[i]) * inv;
      if (!(t > 0 && t < 1)) continue;
      int j = n++;
      for (; j > 0 && cut[j - 1] > t; --j) cut[j] = cut[j - 1];
      cut[j] = t;
    }
  }
  double best = std::min(at(0.0), at(1.0));
  for (int k = 0; k + 1 < n; ++k) {
    const double lo = cut[k], hi = cut[k + 1];
    if (!(hi > lo)) continue;
    const double mid = 0.5 * (lo + hi);
    double qa = 0, qb = 0;  // the piece: qa t^2 + qb t + const
    for (int i = 0; i < 3; ++i) {
      const double x = p0[i] + mid * d[i];
      if (x > h[i] || x < -h[i]) {
        const double off = p0[i] - (x > 0 ? h[i] : -h[i]);
        qa += d[i] * d[i];
        qb += 2 * off * d[i];
      }
    }
    if (qa > 0) best = std::min(best, at(std::clamp(-qb / (2 * qa), lo, hi)));
  }
  return best;
}

//! Exact distance from the segment a-b to the box (0 when they meet) [m].
inline double SegmentBoxDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                 const OrientedBox& box) {
  const Eigen::Matrix3d rt = box.rot.transpose();
  return std::sqrt(SegmentBoxSquaredDistanceLocal(rt * (a - box.center), rt * (b - a), box.half));
}

//! The box's 8 corners; bit 0, 1, 2 of the index pick the sign along x, y, z.
inline std::array<Eigen::Vector3d, 8> BoxCorners(const OrientedBox& box) {
  std::array<Eigen::Vector3d, 8> out;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d s((i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0);
    out[i] = box.center + box.rot * s.cwiseProduct(box.half);
  }
  return out;
}

//! True when the boxes overlap (separating-axis test over the 15 axes: each box's three face
//! normals and the nine edge-edge cross products; Gottschalk, Lin and Manocha's OBB test).
inline bool BoxesOverlap(const OrientedBox& a, const OrientedBox& b) {
  const Eigen::Matrix3d r = a.rot.transpose() * b.rot;
  const Eigen::Vector3d t = a.rot.transpose() * (b.center - a.center);
  // A small epsilon keeps near-parallel edge axes (cross products near zero) from separating.
  const Eigen::Matrix3d ar = r.cwiseAbs().array() + 1e-12;
  const Eigen::Vector3d& ha = a.half;
  const Eigen::Vector3d& hb = b.half;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(t[i]) > ha[i] + hb.dot(ar.row(i))) return false;
  }
  for (int j = 0; j < 3; ++j) {
    if (std::abs(t.dot(r.col(j))) > ha.dot(ar.col(j)) + hb[j]) return false;
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = ha[i1] * ar(i2, j) + ha[i2] * ar(i1, j);
      const double rb = hb[j1] * ar(i, j2) + hb[j2] * ar(i, j1);
      if (std::abs(t[i2] * r(i1, j) - t[i1] * r(i2, j)) > ra + rb) return false;
    }
  }
  return true;
}

//! Exact distance between two boxes (0 when they overlap) [m]. The nearest points of two
//! disjoint convex polytopes can be taken on an edge of one of them (a vertex is on an edge; a
//! face's nearest point to the other body can slide to the face's boundary without getting
//! farther), so the distance is the least of each box's 12 edges to the other box.
inline double BoxBoxDistance(const OrientedBox& a, const OrientedBox& b) {
  if (BoxesOverlap(a, b)) return 0.0;
  static constexpr std::array<std::array<int, 2>, 12> kEdges = {{{0, 1},
                                                                 {2, 3},
                                                                 {4, 5},
                                                                 {6, 7},
                                                                 {0, 2},
                                                                 {1, 3},
                                                                 {4, 6},
                                                                 {5, 7},
                                                                 {0, 4},
                                                                 {1, 5},
                                                                 {2, 6},
                                                                 {3, 7}}};
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [from, to] : {std::pair{&a, &b}, std::pair{&b, &a}}) {
    const std::array<Eigen::Vector3d, 8> k = BoxCorners(*from);
    const Eigen::Matrix3d rt = to->rot.transpose();
    std::array<Eigen::Vector3d, 8> local;
    for (int i = 0; i < 8; ++i) local[i] = rt * (k[i] - to->center);
    for (const auto& e : kEdges) {
      best = std::min(best, SegmentBoxSquaredDistanceLocal(local[e[0]], local[e[1]] - local[e[0]],
                                                           to->half));
    }
  }
  return std::sqrt(best);
}

}  // namespace armplan::collision::analytic
