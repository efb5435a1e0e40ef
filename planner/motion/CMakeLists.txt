# armplan::motion - OMPL planning, simplification, time parameterisation (OMPL stays private).
find_package(ompl REQUIRED)
find_package(NLopt 2.7 REQUIRED CONFIG)
find_package(Boost REQUIRED COMPONENTS serialization filesystem system)
add_library(armplan_motion
  motion_planner.cc
  request_validation.cc
  goal_candidates.cc
  ompl_search.cc
  path_simplification.cc
  cartesian_approach.cc
  time_parameterization.cc
  trajectory_optimizer.cc
)
add_library(armplan::motion ALIAS armplan_motion)
target_include_directories(armplan_motion SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(armplan_motion
  PUBLIC armplan::collision
  PRIVATE armplan_warnings NLopt::nlopt ${OMPL_LIBRARIES} Boost::serialization Boost::filesystem Boost::system)
