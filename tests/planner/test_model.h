// Loads the reference arm config for tests (ARMPLAN_SOURCE_DIR is set by CMake).
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "planner/model/arm_config.h"

namespace armplan::testing {

inline std::string SourcePath(const std::string& relative) {
  return std::string(ARMPLAN_SOURCE_DIR) + "/" + relative;
}

inline ArmModel ReferenceModel() {
  StatusOr<ArmModel> m = LoadArmModel(SourcePath("config/crustcrawler_ax18a.yaml"));
  if (!m.ok()) ADD_FAILURE() << m.status().ToString();
  return m.ok() ? *m : ArmModel{};
}

}  // namespace armplan::testing
