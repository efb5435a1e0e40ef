// Loading and writing the arm's YAML config (config/crustcrawler_ax18a.yaml is the reference).
//
//   StatusOr<ArmModel> model = LoadArmModel("config/crustcrawler_ax18a.yaml");
//
// Loading rejects unknown keys, missing keys, wrong types and values ArmModel::Validate refuses;
// the message starts with the file name and names the key.
#pragma once

#include <string>
#include <string_view>

#include "common/status.h"
#include "planner/model/arm_model.h"

namespace armplan {

StatusOr<ArmModel> LoadArmModel(const std::string& path);
//! Parses YAML text; source_name prefixes error messages (a file name, or "<request>").
StatusOr<ArmModel> ParseArmModel(std::string_view yaml_text, std::string_view source_name);
//! YAML that ParseArmModel reads back to the same model (doubles written round-trip exact).
std::string ArmModelToYaml(const ArmModel& model);
Status SaveArmModel(const ArmModel& model, const std::string& path);

}  // namespace armplan
