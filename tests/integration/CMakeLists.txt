# pytest against a real server process; the client runs from clients/python with this build's
# Python stubs (target armplan_python_stubs, ARMPLAN_PYTHON_STUBS_DIR). One ctest entry per
# test file, so `ctest -j2` runs two at once and each has its own time budget; the page's file
# runs headless Chromium (puppeteer-core from scripts/node/node_modules) and saves its
# screenshot under build/tests/artifacts/view/.
file(GLOB armplan_pytest_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(f ${armplan_pytest_files})
  get_filename_component(name ${f} NAME_WE)
  string(REGEX REPLACE "^test_" "integration_" name ${name})
  set(labels integration)
  if(name STREQUAL "integration_view_page")
    set(labels "integration;browser")
  endif()
  add_test(NAME ${name}
    COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${f}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES
    LABELS "${labels}" TIMEOUT 600
    # The page's follow check is a latency bound: it runs with no other test beside it.
    RUN_SERIAL $<STREQUAL:${name},integration_view_page>
    ENVIRONMENT "ARMPLAN_SERVER_BIN=$<TARGET_FILE:armplan-server>;ARMPLAN_LIDAR_EMULATOR_BIN=$<TARGET_FILE:armplan-lidar-emulator>;ARMPLAN_DXL_EMULATOR_BIN=$<TARGET_FILE:armplan-dxl-emulator>;ARMPLAN_PYTHON_STUBS_DIR=${ARMPLAN_PYTHON_STUBS_DIR}")
endforeach()
