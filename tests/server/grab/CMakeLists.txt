# Executor and grab state machine over real ptys: the AX-18A bus emulator and the UTM-30LX one.
# The executor and the grab controller run their motion on one thread while Stop, Snapshot and
# the emulators' threads come in from others: labelled "concurrency" for the ThreadSanitizer job.
foreach(t executor_test grab_controller_test arm_moves_test)
  armplan_add_unit_test(${t} ${t}.cc LABELS concurrency)
endforeach()
armplan_add_unit_test(lockstep_test lockstep_test.cc)
armplan_add_unit_test(grab_config_test grab_config_test.cc)
armplan_add_unit_test(grip_tuning_test grip_tuning_test.cc)
armplan_add_unit_test(placement_check_test placement_check_test.cc)
armplan_add_unit_test(jaw_fit_test jaw_fit_test.cc)
armplan_add_unit_test(grab_reach_test grab_reach_test.cc)
foreach(t executor_test grab_controller_test arm_moves_test lockstep_test grab_config_test
          grip_tuning_test placement_check_test jaw_fit_test grab_reach_test)
  target_link_libraries(${t} PRIVATE armplan::grab)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# The scan's obstacles: the face box (pure geometry) and grabs around them in the twin, lockstep
# (tests/server/grab/twin_rig.h): only with the twin.
if(ARMPLAN_WITH_TWIN)
  armplan_add_unit_test(scan_obstacles_test scan_obstacles_test.cc)
  target_link_libraries(scan_obstacles_test PRIVATE armplan::grab armplan::twin
                                                    armplan::perception)
  target_compile_definitions(scan_obstacles_test
                             PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  armplan_add_unit_test(put_down_test put_down_test.cc)
  target_link_libraries(put_down_test PRIVATE armplan::grab armplan::twin)
  target_compile_definitions(put_down_test PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
