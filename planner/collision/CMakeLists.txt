# armplan::collision - the arm's collision world on FCL (FCL stays private to this library).
find_package(fcl REQUIRED)
add_library(armplan_collision collision_world.cc collision_queries.cc)
add_library(armplan::collision ALIAS armplan_collision)
target_link_libraries(armplan_collision
  PUBLIC armplan::planner
  PRIVATE armplan_warnings fcl)
