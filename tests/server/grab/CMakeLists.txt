# Executor and grab state machine over real ptys: the AX-18A bus emulator and the UTM-30LX one.
foreach(t executor_test grab_controller_test lockstep_test)
  armplan_add_unit_test(${t} ${t}.cc)
  target_link_libraries(${t} PRIVATE armplan::grab)
  target_compile_definitions(${t} PRIVATE ARMPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
