// The config loader accepts the reference file, round-trips it, and refuses broken files with a
// message that names the key.
#include "planner/model/arm_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tests/planner/test_model.h"

namespace armplan {
namespace {

std::string ReferenceText() {
  std::ifstream in(testing::SourcePath("config/crustcrawler_ax18a.yaml"));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Replaces the first occurrence of `find` in the reference file and parses the result; an empty
// `replacement` with drop_line removes the whole line instead.
Status ParseEdited(const std::string& find, const std::string& replacement,
                   bool drop_line = false) {
  std::string text = ReferenceText();
  const std::size_t at = text.find(find);
  EXPECT_NE(at, std::string::npos) << "not in the reference file: " << find;
  if (at == std::string::npos) return InternalError("pattern not found");
  if (drop_line) {
    const std::size_t begin = text.rfind('\n', at) + 1;
    text.erase(begin, text.find('\n', at) + 1 - begin);
  } else {
    text.replace(at, find.size(), replacement);
  }
  StatusOr<ArmModel> m = ParseArmModel(text, "edited.yaml");
  return m.ok() ? OkStatus() : m.status();
}

TEST(ArmConfigTest, ReferenceConfigLoads) {
  StatusOr<ArmModel> m = LoadArmModel(testing::SourcePath("config/crustcrawler_ax18a.yaml"));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->name, "crustcrawler_ax18a");
  EXPECT_EQ(m->joint(Joint::kShoulder).servos.size(), 2u);
  EXPECT_EQ(m->joint(Joint::kShoulder).servos[1].direction, -1);
}

TEST(ArmConfigTest, WrittenYamlReadsBackIdentical) {
  const ArmModel m = testing::ReferenceModel();
  const std::string yaml = ArmModelToYaml(m);
  StatusOr<ArmModel> back = ParseArmModel(yaml, "written.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(ArmModelToYaml(*back), yaml);
  EXPECT_EQ(back->geometry.shoulder_elevation_rad, m.geometry.shoulder_elevation_rad);
  EXPECT_EQ(back->servo.range_rad, m.servo.range_rad);
}

TEST(ArmConfigTest, MissingFileIsNotFound) {
  StatusOr<ArmModel> m = LoadArmModel("/nonexistent/arm.yaml");
  EXPECT_EQ(m.status().code(), StatusCode::kNotFound);
  EXPECT_NE(m.status().message().find("/nonexistent/arm.yaml"), std::string::npos);
}

struct BrokenCase {
  const char* name;
  const char* find;
  const char* replacement;  // nullptr: drop the line
  const char* expected_in_message;
};

class BrokenConfigTest : public ::testing::TestWithParam<BrokenCase> {};

TEST_P(BrokenConfigTest, IsRefusedWithTheKeyNamed) {
  const BrokenCase& c = GetParam();
  const Status s = c.replacement ? ParseEdited(c.find, c.replacement)
                                 : ParseEdited(c.find, "", /*drop_line=*/true);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(c.expected_in_message), std::string::npos) << s.message();
  EXPECT_EQ(s.message().rfind("edited.yaml: ", 0), 0u) << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BrokenConfigTest,
    ::testing::Values(
        BrokenCase{"NegativeLength", "upper_arm_m: 0.22", "upper_arm_m: -0.22",
                   "geometry.upper_arm_m: expected a length"},
        BrokenCase{"NotANumber", "forearm_m: 0.08", "forearm_m: long",
                   "geometry.forearm_m: expected a number, got 'long'"},
        BrokenCase{"MissingKey", "  forearm_m: 0.08", nullptr,
                   "geometry.forearm_m: expected a value (the key is missing)"},
        BrokenCase{"UnknownKey", "forearm_m: 0.08", "forearm_m: 0.08\n  forarm_m: 0.08",
                   "geometry.forarm_m: unknown key; expected one of:"},
        BrokenCase{"DuplicateServoId", "id: 3,", "id: 2,", "expected a unique ID, got 2"},
        BrokenCase{"PairSameDirection", "id: 3, direction: -1", "id: 3, direction: 1",
                   "mirrored pair needs opposite directions"},
        BrokenCase{"BadDirection", "id: 1, direction: 1", "id: 1, direction: 2",
                   "direction: expected 1 or -1, got 2"},
        BrokenCase{"LimitBeyondTicks", "min_rad: -2.53", "min_rad: -2.9",
                   "joints.base_yaw.servos[0]: joint limit -2.9 rad maps to"},
        BrokenCase{"LimitsReversed", "min_rad: -1.75", "min_rad: 1.8",
                   "joints.shoulder: expected finite min_rad < max_rad"},
        BrokenCase{"NeutralOutsideLimits", "shoulder: 0.0,", "shoulder: 2.0,",
                   "neutral_rad.shoulder: expected a value in"},
        BrokenCase{"ZeroVelocity", "max_velocity_rad_per_s: 3.0", "max_velocity_rad_per_s: 0",
                   "max_velocity_rad_per_s: expected a positive velocity"},
        BrokenCase{"NotYaml", "name: crustcrawler_ax18a", "name: [unclosed", "not valid YAML"},
        BrokenCase{"OldGripperLayout", "palm_padding_m: 0.005 ",
                   "palm: {radius_m: 0.02, padding_m: 0.005}",
                   "collision.links.palm and collision.links.finger_tip_beyond_center_m are "
                   "from an older layout"},
        BrokenCase{"ServoRangeNaN", "range_rad: 5.235987755982989", "range_rad: .nan",
                   "servo.range_rad: expected an angle"}),
    [](const ::testing::TestParamInfo<BrokenCase>& info) { return info.param.name; });

// The collision section is optional (older configs load without it) and checked when present.
TEST(ArmConfigTest, CollisionSectionIsOptionalAndRoundTrips) {
  const ArmModel m = testing::ReferenceModel();
  EXPECT_TRUE(m.collision.configured);
  EXPECT_EQ(m.collision.forearm.radius_m, 0.022);
  StatusOr<ArmModel> back = ParseArmModel(ArmModelToYaml(m), "written.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->collision.chassis.x_min_m, m.collision.chassis.x_min_m);
  EXPECT_EQ(back->collision.workspace_resolution_m, m.collision.workspace_resolution_m);
  const std::string text = ReferenceText();
  StatusOr<ArmModel> without = ParseArmModel(text.substr(0, text.find("\ncollision:")), "old.yaml");
  ASSERT_TRUE(without.ok()) << without.status().ToString();
  EXPECT_FALSE(without->collision.configured);
}

TEST(ArmConfigTest, BrokenCollisionSectionIsRefusedWithTheKeyNamed) {
  Status s = ParseEdited("upper_arm: {radius_m: 0.022", "upper_arm: {radius_m: -0.01");
  EXPECT_NE(s.message().find("collision.links.upper_arm.radius_m: expected a radius"),
            std::string::npos)
      << s.message();
  s = ParseEdited("workspace_resolution_m: 0.01", "workspace_resolution_m: 0");
  EXPECT_NE(s.message().find("collision.workspace_resolution_m: expected a distance"),
            std::string::npos)
      << s.message();
  s = ParseEdited("ground_z_m: -0.13", "ground_z_m: -0.13\n  groundz_m: 1");
  EXPECT_NE(s.message().find("collision.groundz_m: unknown key"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace armplan
