# armplan::common - Status/StatusOr, StrFormat, error macros: what every module may use. Only the
# standard library.
add_library(armplan_common status.cc str_format.cc)
add_library(armplan::common ALIAS armplan_common)
target_include_directories(armplan_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(armplan_common PRIVATE armplan_warnings)
