# armplan::model - the arm model, its config loader and the servo map (joint <-> ticks): all that
# the drivers need of the planner, without NLopt, OMPL or FCL.
add_library(armplan_model
  model/arm_model.cc
  model/arm_config.cc
  model/servo_map.cc
  model/urdf.cc
)
add_library(armplan::model ALIAS armplan_model)
target_include_directories(armplan_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_model
  PUBLIC armplan::common Eigen3::Eigen
  PRIVATE armplan_warnings yaml-cpp)

# armplan-urdf writes the URDF of an arm config; the build runs it on the reference config and
# installs the result (docs/VIEW.md, "URDF").
add_executable(armplan-urdf model/tools/urdf_main.cc)
target_link_libraries(armplan-urdf PRIVATE armplan::model armplan_warnings)
set(ARMPLAN_URDF_FILE ${PROJECT_BINARY_DIR}/share/armplan/crustcrawler_ax18a.urdf
    CACHE INTERNAL "The reference arm's URDF, written by the build")
add_custom_command(OUTPUT ${ARMPLAN_URDF_FILE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/share/armplan
  COMMAND armplan-urdf --config ${PROJECT_SOURCE_DIR}/config/crustcrawler_ax18a.yaml
          --output ${ARMPLAN_URDF_FILE}
  DEPENDS armplan-urdf ${PROJECT_SOURCE_DIR}/config/crustcrawler_ax18a.yaml
  COMMENT "Writing the URDF of config/crustcrawler_ax18a.yaml")
add_custom_target(armplan_urdf ALL DEPENDS ${ARMPLAN_URDF_FILE})
install(TARGETS armplan-urdf RUNTIME DESTINATION bin)
install(FILES ${ARMPLAN_URDF_FILE} DESTINATION share/armplan)

# armplan::planner - kinematics (FK, analytic IK, NLopt refinement) and calibration. No gRPC, no
# devices.
add_library(armplan_planner
  kinematics/forward_kinematics.cc
  kinematics/analytic_ik.cc
  kinematics/ik_refinement.cc
  kinematics/ik_problem.cc
  kinematics/ik_search.cc
  calibration/calibration.cc
  calibration/calibration_model.cc
  calibration/calibration_report.cc
  calibration/calibration_csv.cc
  calibration/tube_section.cc
)
add_library(armplan::planner ALIAS armplan_planner)
find_package(NLopt 2.7 REQUIRED CONFIG)
target_link_libraries(armplan_planner
  PUBLIC armplan::model
  PRIVATE armplan_warnings NLopt::nlopt)
add_subdirectory(perception)
add_subdirectory(collision)
add_subdirectory(motion)
