// Shared between the two halves of armplan_bench_plan: the naive OMPL baseline of plan_bench.cc
// and the hard-scene figures of plan_hard_bench.cc.
#pragma once

#include <vector>

#include "planner/motion/motion_planner.h"

namespace armplan {

struct BaselineOutcome {
  bool solved = false;
  double total_us = 0;
};

//! What a user would write: a new SimpleSetup per query, RRTConnect and every default, FCL mesh
//! links; solve (1 s), simplifySolution(), time-parameterise. The held object is not modelled.
BaselineOutcome RunBaseline(motion::MotionPlanner& planner, const motion::PlanRequest& req,
                            const std::vector<ArmJoints>& goals);

//! The hard scene families against the fair baseline and the RRT* reference (issue 19).
void HardFigures();

}  // namespace armplan
