# pytest against a real server process; the client runs from clients/python with this build's
# Python stubs (target armplan_python_stubs, ARMPLAN_PYTHON_STUBS_DIR).
add_test(NAME integration_pytest
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}
          --ignore=${CMAKE_CURRENT_SOURCE_DIR}/test_view_page.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(integration_pytest PROPERTIES
  LABELS integration TIMEOUT 600
  ENVIRONMENT "ARMPLAN_SERVER_BIN=$<TARGET_FILE:armplan-server>;ARMPLAN_LIDAR_EMULATOR_BIN=$<TARGET_FILE:armplan-lidar-emulator>;ARMPLAN_DXL_EMULATOR_BIN=$<TARGET_FILE:armplan-dxl-emulator>;ARMPLAN_PYTHON_STUBS_DIR=${ARMPLAN_PYTHON_STUBS_DIR}")

# The page in headless Chromium (puppeteer-core from scripts/node/node_modules) against a --sim
# server: a test of its own, with its own time budget; its screenshot goes to
# build/tests/artifacts/view/.
add_test(NAME integration_view_page
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/test_view_page.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(integration_view_page PROPERTIES
  LABELS "integration;browser" TIMEOUT 600
  ENVIRONMENT "ARMPLAN_SERVER_BIN=$<TARGET_FILE:armplan-server>;ARMPLAN_PYTHON_STUBS_DIR=${ARMPLAN_PYTHON_STUBS_DIR}")
