// Path simplification after the search: greedy vertex reduction, seeded random shortcuts, then
// B-spline smoothing by corner cutting. Every change is motion-checked, so the path stays valid;
// vertex reduction checks only the interior of its motions (their ends are checked vertices).
#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "planner/motion/internal/motion_planner_impl.h"

namespace armplan::motion {
namespace {

// Corner-cutting passes of the smoothing; three make a corner into eight short chords.
constexpr int kSmoothingPasses = 3;

}  // namespace

void MotionPlanner::Impl::Simplify(std::vector<ArmJoints>* path, bool smooth, std::uint32_t s,
                                   Clock::time_point deadline) {
  ReduceVertices(path, deadline);
  Shortcut(path, s, deadline);
  if (smooth) Smooth(path, deadline);
}

// From each vertex, jump to the farthest later vertex that a straight motion reaches.
void MotionPlanner::Impl::ReduceVertices(std::vector<ArmJoints>* path,
                                         Clock::time_point deadline) const {
  std::vector<ArmJoints>& p = *path;
  for (std::size_t i = 0; i + 2 < p.size() && Clock::now() < deadline; ++i) {
    for (std::size_t j = p.size() - 1; j > i + 1; --j) {
      if (InteriorValid(p[i], p[j])) {
        p.erase(p.begin() + i + 1, p.begin() + j);
        break;
      }
    }
  }
}

// Two points on different segments; replace what lies between by a straight line when it is
// shorter and free. Stops after six failures in a row.
void MotionPlanner::Impl::Shortcut(std::vector<ArmJoints>* path, std::uint32_t s,
                                   Clock::time_point deadline) const {
  std::vector<ArmJoints>& p = *path;
  std::mt19937 rng(s);
  int failures = 0;
  const int attempts = std::min<int>(24, 4 * static_cast<int>(p.size()));
  for (int a = 0; a < attempts && p.size() > 2 && failures < 6 && Clock::now() < deadline; ++a) {
    std::uniform_int_distribution<std::size_t> seg(0, p.size() - 2);
    std::size_t i = seg(rng), j = seg(rng);
    if (i == j) continue;
    if (i > j) std::swap(i, j);
    std::uniform_real_distribution<double> u(0, 1);
    const ArmJoints qa = Lerp(p[i], p[i + 1], u(rng)), qb = Lerp(p[j], p[j + 1], u(rng));
    double old_len = JointDistance(qa, p[i + 1]) + JointDistance(p[j], qb);
    for (std::size_t k = i + 1; k < j; ++k) old_len += JointDistance(p[k], p[k + 1]);
    if (JointDistance(qa, qb) >= old_len - 1e-6 || !MotionValid(qa, qb)) {
      ++failures;
      continue;
    }
    failures = 0;
    std::vector<ArmJoints> next(p.begin(), p.begin() + i + 1);
    next.push_back(qa);
    next.push_back(qb);
    next.insert(next.end(), p.begin() + j + 1, p.end());
    p = std::move(next);
  }
}

// Chaikin corner cutting: each pass replaces a corner by points a quarter of the way along its
// two segments, so the path converges to the quadratic B-spline of its vertices. The passes
// never move a point across a segment's midpoint, so each corner is smoothed on its own, from
// the midpoint of the segment before it to the midpoint of the one after (the path's ends for
// the first and last corner): the same cuts as passes over the whole path. A corner's three
// passes are made unchecked and their polyline checked once (one pass's worth of checks
// instead of three); when that fails they are redone checking each cut, a blocked cut keeping
// its corner. Only new segments are checked (the first and last lie on the path).
void MotionPlanner::Impl::Smooth(std::vector<ArmJoints>* path, Clock::time_point deadline) const {
  const std::vector<ArmJoints>& p = *path;
  if (p.size() < 3) return;
  auto passes = [&](std::vector<ArmJoints> c, bool checked) {
    for (int pass = 0; pass < kSmoothingPasses && c.size() > 2; ++pass) {
      std::vector<ArmJoints> next = {c.front()};
      next.reserve(2 * c.size());
      for (std::size_t i = 1; i + 1 < c.size(); ++i) {
        const ArmJoints a = Lerp(c[i - 1], c[i], i == 1 ? 0.5 : 0.75);
        const ArmJoints b = Lerp(c[i], c[i + 1], i + 2 == c.size() ? 0.5 : 0.25);
        next.push_back(a);
        if (checked && !MotionValid(a, b)) next.push_back(c[i]);
        next.push_back(b);
      }
      next.push_back(c.back());
      c = std::move(next);
    }
    return c;
  };
  std::vector<ArmJoints> out = {p.front()};
  out.reserve(p.size() * 12);
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    const ArmJoints from = i == 1 ? p.front() : Lerp(p[i - 1], p[i], 0.5);
    const ArmJoints to = i + 2 == p.size() ? p.back() : Lerp(p[i], p[i + 1], 0.5);
    std::vector<ArmJoints> corner = {from, p[i], to};
    if (Clock::now() < deadline) {
      std::vector<ArmJoints> cut = passes(corner, false);
      bool ok = true;
      for (std::size_t k = 1; ok && k + 2 < cut.size(); ++k) ok = MotionValid(cut[k], cut[k + 1]);
      corner = ok ? std::move(cut) : passes(corner, true);
    }
    out.insert(out.end(), corner.begin() + 1, corner.end());
  }
  *path = std::move(out);
}

}  // namespace armplan::motion
