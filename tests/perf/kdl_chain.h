// The arm as an orocos KDL chain (base yaw, shoulder, elbow), for same-run baselines. The
// wrist roll does not move the gripper centre, so position-only solvers get three joints.
#pragma once

#include <kdl/chain.hpp>

#include "planner/model/arm_model.h"

namespace armplan::bench {

//! Segment frames match planner/kinematics/forward_kinematics.cc: after the yaw the shoulder
//! sits at |A| (cos alpha, 0, sin alpha); the upper arm runs along the shoulder frame's z; at
//! zero elbow the forearm runs along x and D along z, so the tip is at (|C_new|, 0, |D|).
inline KDL::Chain MakeKdlChain(const ArmModel& m, double gripper_reach_m) {
  const ArmGeometry& g = m.geometry;
  KDL::Chain chain;
  chain.addSegment(KDL::Segment(
      KDL::Joint(KDL::Joint::RotZ),
      KDL::Frame(KDL::Vector(g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad), 0,
                             g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad)))));
  chain.addSegment(
      KDL::Segment(KDL::Joint(KDL::Joint::RotY), KDL::Frame(KDL::Vector(0, 0, g.upper_arm_m))));
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotY),
                                KDL::Frame(KDL::Vector(g.forearm_m, 0, gripper_reach_m))));
  return chain;
}

}  // namespace armplan::bench
