// The reference arm config for benchmarks, loaded once (ARMPLAN_SOURCE_DIR is set by CMake);
// a benchmark without it cannot run, so a load failure exits with the reason.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "planner/model/arm_config.h"

namespace armplan::bench {

inline const ArmModel& ReferenceModel() {
  static const ArmModel model = [] {
    StatusOr<ArmModel> m =
        LoadArmModel(std::string(ARMPLAN_SOURCE_DIR) + "/config/crustcrawler_ax18a.yaml");
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
      std::exit(1);
    }
    return *m;
  }();
  return model;
}

}  // namespace armplan::bench
