// armplan-urdf: writes the URDF of an arm config (the build runs it for the install).
//
//   armplan-urdf --config config/crustcrawler_ax18a.yaml [--output arm.urdf]
//
// Without --output the URDF goes to stdout. Exit code 2 for a bad command line or config.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "planner/model/arm_config.h"
#include "planner/model/urdf.h"

int main(int argc, char** argv) {
  std::string config_path, output_path;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--config" || arg == "--output") && i + 1 < argc) {
      (arg == "--config" ? config_path : output_path) = argv[++i];
    } else {
      std::cerr << "usage: armplan-urdf --config FILE [--output FILE]\n"
                << "armplan-urdf: expected --config FILE or --output FILE, got '" << arg << "'\n";
      return 2;
    }
  }
  if (config_path.empty()) {
    std::cerr << "usage: armplan-urdf --config FILE [--output FILE]\n";
    return 2;
  }
  armplan::StatusOr<armplan::ArmModel> model = armplan::LoadArmModel(config_path);
  if (!model.ok()) {
    std::cerr << "armplan-urdf: " << model.status().ToString() << "\n";
    return 2;
  }
  const std::string urdf = armplan::ArmModelToUrdf(*model);
  if (output_path.empty()) {
    std::cout << urdf;
    return std::cout ? 0 : 1;
  }
  std::ofstream out(output_path, std::ios::binary | std::ios::trunc);
  out << urdf;
  out.close();
  if (!out) {
    std::cerr << "armplan-urdf: cannot write " << output_path << "\n";
    return 1;
  }
  return 0;
}
