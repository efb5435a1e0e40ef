# Device drivers and emulators: no gRPC here (ARCHITECTURE.md).
add_subdirectory(serial)
add_subdirectory(dynamixel)
add_subdirectory(hokuyo)
if(ARMPLAN_WITH_TWIN)
  add_subdirectory(twin)
endif()
