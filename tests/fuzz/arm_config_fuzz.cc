// libFuzzer target for the arm config loader (YAML text from a file or a Calibrate reply).
//
// Beyond ASan/UBSan's no-crash: a text that loads writes YAML that loads to the same YAML.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "planner/model/arm_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  armplan::StatusOr<armplan::ArmModel> m = armplan::ParseArmModel(text, "fuzz.yaml");
  if (!m.ok()) return 0;
  const std::string yaml = armplan::ArmModelToYaml(*m);
  armplan::StatusOr<armplan::ArmModel> back = armplan::ParseArmModel(yaml, "written.yaml");
  if (!back.ok() || armplan::ArmModelToYaml(*back) != yaml) std::abort();
  return 0;
}
