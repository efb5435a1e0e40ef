# Device drivers and emulators: no gRPC here (ARCHITECTURE.md).
add_subdirectory(serial)
add_subdirectory(dynamixel)
add_subdirectory(hokuyo)
add_subdirectory(twin)
