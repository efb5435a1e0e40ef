// Calibration samples from CSV (docs/CALIBRATION.md): a header row naming the columns, '#'
// comments, joints in radians or in ticks of the joint's first servo.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "planner/calibration/calibration.h"
#include "planner/model/servo_map.h"

namespace armplan::calibration {
namespace {

using Columns = std::map<std::string, int>;  // column name -> index in the row

const char* const kJointNames[4] = {"base_yaw", "shoulder", "elbow", "wrist_roll"};

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

bool ParseDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, *v);
  return ec == std::errc() && ptr == end && std::isfinite(*v);
}

// The header row: known names, none twice, frame/x/y present, one of rad/ticks per joint and
// one way to give the jaw.
Status ParseHeader(const std::vector<std::string>& cells, const std::string& where, Columns* col) {
  static const std::vector<std::string> known = {"frame",
                                                 "x_m",
                                                 "y_m",
                                                 "z_m",
                                                 "base_yaw_rad",
                                                 "base_yaw_ticks",
                                                 "shoulder_rad",
                                                 "shoulder_ticks",
                                                 "elbow_rad",
                                                 "elbow_ticks",
                                                 "wrist_roll_rad",
                                                 "wrist_roll_ticks",
                                                 "jaw_opening_m",
                                                 "gripper_rad",
                                                 "gripper_ticks"};
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (std::find(known.begin(), known.end(), cells[i]) == known.end()) {
      return InvalidArgumentError(where + "unknown column \"" + cells[i] +
                                  "\"; expected names from docs/CALIBRATION.md");
    }
    if (!col->emplace(cells[i], static_cast<int>(i)).second) {
      return InvalidArgumentError(where + "column \"" + cells[i] + "\" appears twice");
    }
  }
  for (const char* req : {"frame", "x_m", "y_m"}) {
    if (!col->count(req)) {
      return InvalidArgumentError(where + "expected a column \"" + req + "\" in the header");
    }
  }
  for (int j = 0; j < 3; ++j) {
    const std::string n = kJointNames[j];
    if (col->count(n + "_rad") == col->count(n + "_ticks")) {
      return InvalidArgumentError(where + "expected exactly one of \"" + n + "_rad\" and \"" + n +
                                  "_ticks\" in the header");
    }
  }
  if (col->count("jaw_opening_m") + col->count("gripper_rad") + col->count("gripper_ticks") != 1) {
    return InvalidArgumentError(where +
                                "expected exactly one of \"jaw_opening_m\", \"gripper_rad\", "
                                "\"gripper_ticks\" in the header");
  }
  return OkStatus();
}

// One data row into *s; the first bad cell is the error.
Status ParseRow(const std::vector<std::string>& cells, const std::string& where, const Columns& col,
                const ArmModel& nominal, CalibrationSample* s) {
  if (cells.size() != col.size()) {
    return InvalidArgumentError(where + "expected " + std::to_string(col.size()) + " fields, got " +
                                std::to_string(cells.size()));
  }
  const std::string& frame = cells[col.at("frame")];
  if (frame == "base") {
    s->frame = SampleFrame::kArmBase;
  } else if (frame == "lidar") {
    s->frame = SampleFrame::kLidar;
  } else {
    return InvalidArgumentError(where + "frame: expected \"base\" or \"lidar\", got \"" + frame +
                                "\"");
  }
  auto number = [&](const std::string& name, double* v) -> Status {
    const std::string& cell = cells[col.at(name)];
    if (!ParseDouble(cell, v)) {
      return InvalidArgumentError(where + name + ": expected a finite number, got \"" + cell +
                                  "\"");
    }
    return OkStatus();
  };
  auto ticks = [&](const std::string& name, Joint joint, double* angle) -> Status {
    double t = 0;
    if (Status st = number(name, &t); !st.ok()) return st;
    if (t != std::floor(t)) {
      return InvalidArgumentError(where + name + ": expected whole ticks, got \"" +
                                  cells[col.at(name)] + "\"");
    }
    const JointSpec& spec = nominal.joint(joint);
    *angle = TicksToJoint(nominal.servo, spec.servos.front(), static_cast<int>(t));
    return OkStatus();
  };
  for (int j = 0; j < 4; ++j) {
    const std::string n = kJointNames[j];
    Status st = OkStatus();
    if (col.count(n + "_rad")) {
      st = number(n + "_rad", &s->joints_rad[j]);
    } else if (col.count(n + "_ticks")) {
      st = ticks(n + "_ticks", static_cast<Joint>(j), &s->joints_rad[j]);
    }
    if (!st.ok()) return st;
  }
  Status st = number("x_m", &s->observed_m.x());
  if (st.ok()) st = number("y_m", &s->observed_m.y());
  if (st.ok() && s->frame == SampleFrame::kArmBase) {
    if (!col.count("z_m")) {
      return InvalidArgumentError(where +
                                  "z_m: expected a height for a \"base\" sample, but "
                                  "the header has no z_m column");
    }
    st = number("z_m", &s->observed_m.z());
  }
  if (!st.ok()) return st;
  if (col.count("jaw_opening_m")) return number("jaw_opening_m", &s->jaw_opening_m);
  double g = 0;
  st = col.count("gripper_rad") ? number("gripper_rad", &g)
                                : ticks("gripper_ticks", Joint::kGripper, &g);
  s->jaw_opening_m = nominal.JawOpeningFromGripperAngle(g);
  return st;
}

}  // namespace

StatusOr<std::vector<CalibrationSample>> ParseCalibrationCsv(std::string_view text,
                                                             std::string_view source_name,
                                                             const ArmModel& nominal) {
  const std::string src(source_name);
  std::istringstream in{std::string(text)};
  std::string line;
  int line_no = 0;
  Columns col;
  std::vector<CalibrationSample> out;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::vector<std::string> cells = SplitCsvLine(line);
    const std::string where = src + ":" + std::to_string(line_no) + ": ";
    if (col.empty()) {
      if (Status s = ParseHeader(cells, where, &col); !s.ok()) return s;
      continue;
    }
    CalibrationSample s;
    if (Status st = ParseRow(cells, where, col, nominal, &s); !st.ok()) return st;
    out.push_back(s);
  }
  if (col.empty()) return InvalidArgumentError(src + ": expected a header row, got no lines");
  return out;
}

StatusOr<std::vector<CalibrationSample>> ReadCalibrationCsv(const std::string& path,
                                                            const ArmModel& nominal) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open the samples file");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseCalibrationCsv(text.str(), path, nominal);
}

}  // namespace armplan::calibration
