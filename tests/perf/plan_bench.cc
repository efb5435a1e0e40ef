// Motion planning benchmark (docs/MOTION.md, "Reading the bench"): the scene families of
// tests/planner/motion/scenes.h, plan + simplify + time-parameterise per problem, and in the same
// run the baseline a user would write: OMPL RRTConnect with defaults, a new SimpleSetup per
// query, the default validity resolution, FCL mesh (BVH) links against an FCL DynamicAABBTree.
// The hard families and the fair baseline are in plan_hard_bench.cc (same binary, same run).
#include <benchmark/benchmark.h>
#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/broadphase/default_broadphase_callbacks.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>

#include "planner/model/arm_config.h"
#include "planner/motion/motion_planner.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/plan_baselines.h"
#include "tests/perf/reference_model.h"
#include "tests/planner/motion/scenes.h"

namespace armplan {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;

using Clock = std::chrono::steady_clock;
double Us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

// CPU time of this thread [us]: unlike wall time it leaves out preemption by other processes,
// which on this shared 2-core machine comes in 4 ms scheduler slices and sets the wall tail.
double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

const ArmModel& Model() { return bench::ReferenceModel(); }

// A capsule as a triangle mesh (12 around, 4 rings per cap), centred, along z.
std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> CapsuleMesh(double radius, double length) {
  std::vector<fcl::Vector3d> v;
  std::vector<fcl::Triangle> t;
  const int around = 12, rings = 4;
  std::vector<std::pair<double, double>> profile;  // (z, r) from bottom to top
  for (int k = 0; k <= rings; ++k) {
    const double a = -M_PI / 2 + M_PI / 2 * k / rings;
    profile.push_back({-0.5 * length + radius * std::sin(a), radius * std::cos(a)});
  }
  for (int k = 0; k <= rings; ++k) {
    const double a = M_PI / 2 * k / rings;
    profile.push_back({0.5 * length + radius * std::sin(a), radius * std::cos(a)});
  }
  for (const auto& [z, r] : profile) {
    for (int i = 0; i < around; ++i) {
      const double a = 2 * M_PI * i / around;
      v.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  }
  for (std::size_t k = 0; k + 1 < profile.size(); ++k) {
    for (int i = 0; i < around; ++i) {
      const int a = static_cast<int>(k) * around + i,
                b = static_cast<int>(k) * around + (i + 1) % around;
      t.emplace_back(a, b, a + around);
      t.emplace_back(b, b + around, a + around);
    }
  }
  auto mesh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  mesh->beginModel();
  mesh->addSubModel(v, t);
  mesh->endModel();
  return mesh;
}

// The baseline's world: link meshes against FCL primitives in a DynamicAABBTree, per query.
class BaselineChecker {
 public:
  BaselineChecker(const motion::MotionPlanner& planner, const collision::Scene& scene, double jaw_m)
      : planner_(planner) {
    const ArmModel& m = planner.model();
    const CollisionGeometry& c = m.collision;
    // Meshes are built once per process (a user loads them at start-up); the rest per query.
    static const std::vector<std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>>> meshes = [&] {
      std::vector<std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>>> out;
      const std::array<collision::Capsule, collision::kNumLinkCapsules> caps =
          planner.world().LinkCapsules({0, 0, 0, 0});
      for (int k = 0; k < collision::kNumLinkCapsules; ++k) {
        out.push_back(CapsuleMesh(caps[k].radius_m, (caps[k].b_m - caps[k].a_m).norm()));
      }
      return out;
    }();
    for (int k = 0; k < collision::kNumLinkCapsules; ++k) {
      links_.push_back(std::make_unique<fcl::CollisionObjectd>(meshes[k]));
    }
    auto add = [&](std::shared_ptr<fcl::CollisionGeometryd> g, const fcl::Transform3d& tf) {
      world_.push_back(std::make_unique<fcl::CollisionObjectd>(g, tf));
      manager_.registerObject(world_.back().get());
    };
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    tf.translation() = Eigen::Vector3d(0, 0, c.ground_z_m - 0.5);
    add(std::make_shared<fcl::Boxd>(4.0, 4.0, 1.0), tf);
    for (const AlignedBoxSpec* b : {&c.chassis, &c.lidar_housing}) {
      tf.translation() =
          Eigen::Vector3d(0.5 * (b->x_min_m + b->x_max_m), 0.5 * (b->y_min_m + b->y_max_m),
                          0.5 * (b->z_min_m + b->z_max_m));
      add(std::make_shared<fcl::Boxd>(b->x_max_m - b->x_min_m + 2 * b->padding_m,
                                      b->y_max_m - b->y_min_m + 2 * b->padding_m,
                                      b->z_max_m - b->z_min_m + 2 * b->padding_m),
          tf);
    }
    for (const collision::CylinderObstacle& cyl : scene.cylinders) {
      tf.setIdentity();
      tf.translation() = Eigen::Vector3d(cyl.x_m, cyl.y_m, 0.5 * (cyl.z_min_m + cyl.z_max_m));
      add(std::make_shared<fcl::Cylinderd>(cyl.radius_m + cyl.padding_m,
                                           cyl.z_max_m - cyl.z_min_m + 2 * cyl.padding_m),
          tf);
    }
    for (const collision::BoxObstacle& b : scene.boxes) {
      tf.setIdentity();
      tf.linear() = Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      tf.translation() = b.center_m;
      add(std::make_shared<fcl::Boxd>(b.size_m + Eigen::Vector3d::Constant(2 * b.padding_m)), tf);
    }
    manager_.setup();
    (void)jaw_m;
  }

  bool Valid(const ArmJoints& q) {
    const std::array<collision::Capsule, collision::kNumLinkCapsules> caps =
        planner_.world().LinkCapsules(q);
    for (int k = 0; k < collision::kNumLinkCapsules; ++k) {
      const Eigen::Vector3d dir = (caps[k].b_m - caps[k].a_m).normalized();
      fcl::Transform3d tf = fcl::Transform3d::Identity();
      tf.linear() =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), dir).toRotationMatrix();
      tf.translation() = 0.5 * (caps[k].a_m + caps[k].b_m);
      links_[k]->setTransform(tf);
      links_[k]->computeAABB();
      fcl::DefaultCollisionData<double> data;
      manager_.collide(links_[k].get(), &data, fcl::DefaultCollisionFunction);
      if (data.result.isCollision()) return false;
    }
    for (int k = 3; k < collision::kNumLinkCapsules; ++k) {
      fcl::CollisionRequestd req;
      fcl::CollisionResultd res;
      if (fcl::collide(links_[0].get(), links_[k].get(), req, res) > 0) return false;
    }
    return true;
  }

 private:
  const motion::MotionPlanner& planner_;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> links_, world_;
  fcl::DynamicAABBTreeCollisionManagerd manager_;
};

}  // namespace

// What a user would write: a new SimpleSetup per query, RRTConnect and every default.
BaselineOutcome RunBaseline(motion::MotionPlanner& planner, const motion::PlanRequest& req,
                            const std::vector<ArmJoints>& goals) {
  const Clock::time_point t0 = Clock::now();
  BaselineChecker checker(planner, req.scene, req.jaw_opening_m);
  auto space = std::make_shared<ob::RealVectorStateSpace>(kNumArmJoints);
  ob::RealVectorBounds bounds(kNumArmJoints);
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    bounds.setLow(i, planner.model().joints[i].min_rad);
    bounds.setHigh(i, planner.model().joints[i].max_rad);
  }
  space->setBounds(bounds);
  og::SimpleSetup ss(space);
  ss.setStateValidityChecker([&](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    return checker.Valid({v->values[0], v->values[1], v->values[2], v->values[3]});
  });
  ob::ScopedState<> start(space);
  for (std::size_t i = 0; i < kNumArmJoints; ++i) start[i] = req.start_rad[i];
  ss.setStartState(start);
  auto goal = std::make_shared<ob::GoalStates>(ss.getSpaceInformation());
  for (const ArmJoints& g : goals) {
    ob::ScopedState<> s(space);
    for (std::size_t i = 0; i < kNumArmJoints; ++i) s[i] = g[i];
    goal->addState(s);
  }
  ss.setGoal(goal);
  ss.setPlanner(std::make_shared<og::RRTConnect>(ss.getSpaceInformation()));
  BaselineOutcome out;
  if (ss.solve(1.0) == ob::PlannerStatus::EXACT_SOLUTION) {
    ss.simplifySolution();
    std::vector<ArmJoints> path;
    for (const ob::State* s : ss.getSolutionPath().getStates()) {
      const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
      path.push_back({v->values[0], v->values[1], v->values[2], v->values[3]});
    }
    out.solved =
        motion::TimeParameterize(path, motion::LimitsFromModel(planner.model(), 1, 1), 0.02).ok();
  }
  out.total_us = Us(t0, Clock::now());
  return out;
}

namespace {

// The goal branches our planner would accept, found untimed, for the baseline's goal.
std::vector<ArmJoints> ValidGoals(motion::MotionPlanner& planner, const motion::PlanRequest& req) {
  std::vector<ArmJoints> out;
  const Eigen::Vector2d xy = req.goal.grasp_xy_m;
  const double r = xy.norm();
  kinematics::IkResult ik = planner.world().kinematics().SolveFourVector(
      xy * ((r - req.goal.approach_distance_m) / r),
      {.jaw_opening_m = req.jaw_opening_m, .wrist_roll_rad = req.goal.wrist_roll_rad});
  for (const kinematics::IkSolution& s : ik.solutions()) {
    if (planner.CheckState(s.joints_rad, req.jaw_opening_m, req.scene).valid)
      out.push_back(s.joints_rad);
  }
  return out;
}

void BM_PlanOneTarget(benchmark::State& state) {
  static std::unique_ptr<motion::MotionPlanner> planner =
      motion::MotionPlanner::Create(Model()).value();
  testing::ProblemGenerator gen(planner.get(), 1);
  const motion::PlanRequest req = gen.Make("one_target").request;
  for (auto _ : state) benchmark::DoNotOptimize(planner->Plan(req).code);
}
BENCHMARK(BM_PlanOneTarget)->Unit(benchmark::kMicrosecond);

void Figures() {
  // ARMPLAN_PLAN_ONLY=hard: the hard families alone (for tuning the planner on them).
  if (const char* only = std::getenv("ARMPLAN_PLAN_ONLY"); only && std::string(only) == "hard") {
    HardFigures();
    return;
  }
  std::unique_ptr<motion::MotionPlanner> planner = motion::MotionPlanner::Create(Model()).value();
  const int per_family = bench::Quick() ? 30 : 100;
  const int baseline_every = bench::Quick() ? 5 : 2;
  testing::ProblemGenerator gen(planner.get(), 4242);
  std::vector<double> total_cpu_us;
  std::vector<double> total_us, infeasible_us, ours_on_baseline_set, baseline_us;
  std::vector<double> sampled_baseline_us, sampled_ours_us;  // problems our planner sampled
  int feasible = 0, solved = 0, direct = 0, baseline_solved = 0, baseline_n = 0;
  std::map<std::string, std::vector<double>> by_family;
  std::vector<double> sampled_plan_us, sampled_simplify_us, sampled_param_us, sampled_checks;
  std::map<std::string, int> codes;
  for (const std::string& family : testing::PlanFamilies()) {
    for (int k = 0; k < per_family; ++k) {
      testing::PlanProblem p = gen.Make(family);
      const double cpu0 = ThreadCpuUs();
      const Clock::time_point t0 = Clock::now();
      const motion::PlanResult r = planner->Plan(p.request);
      const double us = Us(t0, Clock::now());
      const double cpu_us = ThreadCpuUs() - cpu0;
      ++codes[motion::PlanCodeName(r.code)];
      const bool rejected = r.code == motion::PlanCode::kGoalInCollision ||
                            r.code == motion::PlanCode::kNoIkSolution ||
                            r.code == motion::PlanCode::kStartStateInCollision;
      if (rejected) {
        infeasible_us.push_back(us);
        continue;
      }
      ++feasible;
      total_us.push_back(us);
      total_cpu_us.push_back(cpu_us);
      if (us > 2000 && std::getenv("ARMPLAN_PLAN_BENCH_VERBOSE")) {
        std::fprintf(stderr,
                     "plan_bench: slow %s #%d %.0f us (cpu %.0f): plan %.0f simplify %.0f time "
                     "%.0f, %llu checks, %zu -> %zu waypoints, direct %d\n",
                     family.c_str(), k, us, cpu_us, r.stats.planning_s * 1e6,
                     r.stats.simplify_s * 1e6, r.stats.parameterize_s * 1e6,
                     static_cast<unsigned long long>(r.stats.collision_checks),
                     r.stats.raw_waypoints, r.stats.final_waypoints, r.stats.direct_connection);
      }
      by_family[family].push_back(us);
      if (r.code == motion::PlanCode::kSuccess) {
        ++solved;
        direct += r.stats.direct_connection;
        if (!r.stats.direct_connection) {
          sampled_plan_us.push_back(r.stats.planning_s * 1e6);
          sampled_simplify_us.push_back(r.stats.simplify_s * 1e6);
          sampled_param_us.push_back(r.stats.parameterize_s * 1e6);
          sampled_checks.push_back(static_cast<double>(r.stats.collision_checks));
        }
      } else {
        std::fprintf(stderr, "plan_bench: %s #%d: %s: %s\n", family.c_str(), k,
                     motion::PlanCodeName(r.code), r.message.c_str());
      }
      // ARMPLAN_PLAN_BENCH_NO_BASELINE=1 leaves the baseline out (for profiling our planner).
      if (k % baseline_every == 0 && !std::getenv("ARMPLAN_PLAN_BENCH_NO_BASELINE")) {
        const BaselineOutcome b = RunBaseline(*planner, p.request, ValidGoals(*planner, p.request));
        ++baseline_n;
        baseline_solved += b.solved;
        baseline_us.push_back(b.total_us);
        ours_on_baseline_set.push_back(us);
        if (r.code == motion::PlanCode::kSuccess && !r.stats.direct_connection) {
          sampled_baseline_us.push_back(b.total_us);
          sampled_ours_us.push_back(us);
        }
      }
    }
  }
  // Constructed infeasible goals: a drum around the target, so every branch collides.
  for (int k = 0; k < per_family; ++k) {
    testing::PlanProblem p = gen.Make("one_target");
    collision::CylinderObstacle drum = p.request.scene.cylinders[0];
    drum.radius_m = 0.09;
    drum.z_max_m = 0.35;
    p.request.scene.cylinders.push_back(drum);
    const Clock::time_point t0 = Clock::now();
    const motion::PlanResult r = planner->Plan(p.request);
    const double us = Us(t0, Clock::now());
    if (r.code != motion::PlanCode::kSuccess) infeasible_us.push_back(us);
  }
  const bench::Distribution all = bench::Summarize(total_us);
  const bench::Distribution inf = bench::Summarize(infeasible_us);
  const bench::Distribution ours_b = bench::Summarize(ours_on_baseline_set);
  const bench::Distribution base = bench::Summarize(baseline_us);
  for (const auto& [code, n] : codes) std::fprintf(stderr, "plan_bench: %s %d\n", code.c_str(), n);
  bench::Metric("plan.success_rate", feasible ? double(solved) / feasible : 0, "ratio",
                "SUCCESS over problems not rejected before sampling (" + std::to_string(feasible) +
                    " problems, 5 families)");
  bench::Metric("plan.direct_fraction", feasible ? double(direct) / feasible : 0, "ratio",
                "feasible problems solved by the straight joint-space line, no sampling");
  bench::Metric("plan.total.median_us", all.median, "us",
                "plan + simplify + time-parameterise, one call");
  bench::Metric("plan.total.p95_us", all.p95, "us", "plan + simplify + time-parameterise");
  bench::Metric("plan.total.p99_us", all.p99, "us", "plan + simplify + time-parameterise");
  bench::Metric("plan.total.max_us", all.max, "us", "plan + simplify + time-parameterise");
  const bench::Distribution cpu = bench::Summarize(total_cpu_us);
  bench::Metric("plan.total.cpu_median_us", cpu.median, "us",
                "thread CPU time of the same calls (no preemption)");
  bench::Metric("plan.total.cpu_p99_us", cpu.p99, "us",
                "thread CPU time of the same calls (no preemption)");
  for (const auto& [family, v] : by_family) {
    bench::Metric("plan." + family + ".median_us", bench::Summarize(v).median, "us",
                  "median of the family");
  }
  bench::Metric("plan.sampled.planning.median_us", bench::Summarize(sampled_plan_us).median, "us",
                "problems that needed the sampler: IK, direct try and RRTConnect");
  bench::Metric("plan.sampled.simplify.median_us", bench::Summarize(sampled_simplify_us).median,
                "us", "problems that needed the sampler: shortcut, vertex reduction, B-spline");
  bench::Metric("plan.sampled.parameterize.median_us", bench::Summarize(sampled_param_us).median,
                "us", "problems that needed the sampler: time parameterisation");
  bench::Metric("plan.sampled.collision_checks.median", bench::Summarize(sampled_checks).median,
                "count", "problems that needed the sampler: states checked per plan");
  bench::Metric("plan.infeasible.median_us", inf.median, "us",
                "rejected before sampling (goal in collision / no IK), " +
                    std::to_string(inf.count) + " problems");
  bench::Metric(
      "plan.baseline.total.median_us", base.median, "us",
      "OMPL RRTConnect defaults, new SimpleSetup per query, default resolution, FCL mesh links (" +
          std::to_string(baseline_n) + " problems)");
  bench::Metric("plan.baseline.success_rate", baseline_n ? double(baseline_solved) / baseline_n : 0,
                "ratio", "baseline SUCCESS within 1 s on the same problems");
  const double sampled_ours = bench::Summarize(sampled_ours_us).median;
  bench::Metric("plan.sampled.speedup_vs_baseline",
                sampled_ours > 0 ? bench::Summarize(sampled_baseline_us).median / sampled_ours : 0, "ratio",
                "the same ratio on the problems the direct line could not solve (" +
                    std::to_string(sampled_ours_us.size()) + " problems)");
  bench::Metric("plan.speedup_vs_baseline", ours_b.median > 0 ? base.median / ours_b.median : 0,
                "ratio", "baseline median over ours on the same problems");
  HardFigures();
}

}  // namespace
}  // namespace armplan

int main(int argc, char** argv) { return armplan::bench::Main(argc, argv, armplan::Figures); }
