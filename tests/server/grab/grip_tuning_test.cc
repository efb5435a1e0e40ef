// The grip threshold suggestion: separated sets give a threshold strictly above every close on
// air and at or below every contact on the object, with margins that add up to the gap;
// overlapping sets give none and say by how much; bad input is refused with the index.
#include "server/grab/grip_tuning.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <string>
#include <vector>

namespace armplan::grab {
namespace {

TEST(GripTuning, SeparatedSetsGiveTheMidpointAndItsMargins) {
  StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold({180, 205, 190}, {420, 455, 431});
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_TRUE(s->separated);
  EXPECT_EQ(s->air.count, 3);
  EXPECT_EQ(s->air.min, 180);
  EXPECT_EQ(s->air.median, 190);
  EXPECT_EQ(s->air.max, 205);
  EXPECT_EQ(s->object.min, 420);
  EXPECT_EQ(s->object.median, 431);
  EXPECT_EQ(s->object.max, 455);
  // Gap 215: the threshold splits it, rounded up.
  EXPECT_EQ(s->load_threshold, 313);
  EXPECT_EQ(s->air_margin, 108);
  EXPECT_EQ(s->object_margin, 107);
  EXPECT_DOUBLE_EQ(s->air_margin_fraction, 108.0 / 313.0);
  EXPECT_DOUBLE_EQ(s->object_margin_fraction, 107.0 / 313.0);
  EXPECT_NE(s->message.find("threshold 313"), std::string::npos) << s->message;
}

TEST(GripTuning, EvenCountsTakeTheMeanOfTheMiddleTwo) {
  const LoadDistribution d = Summarize({40, 10, 30, 20});
  EXPECT_EQ(d.count, 4);
  EXPECT_EQ(d.min, 10);
  EXPECT_DOUBLE_EQ(d.median, 25.0);
  EXPECT_EQ(d.max, 40);
}

TEST(GripTuning, AGapOfOneStillSeparatesWithAZeroObjectMargin) {
  StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold({299, 300}, {301, 350});
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE(s->separated);
  EXPECT_EQ(s->load_threshold, 301);  // air 300 < 301 <= object 301
  EXPECT_EQ(s->air_margin, 1);
  EXPECT_EQ(s->object_margin, 0);
}

TEST(GripTuning, OverlappingSetsGiveNoThresholdAndTheNumbers) {
  StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold({150, 320, 170}, {300, 400, 410});
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_FALSE(s->separated);
  EXPECT_EQ(s->load_threshold, 0);
  // The air's max (320) against the object's min (300), and how many runs are on the wrong side.
  EXPECT_NE(s->message.find("overlap by 20"), std::string::npos) << s->message;
  EXPECT_NE(s->message.find("1 of 3 air runs at or above 300"), std::string::npos) << s->message;
  EXPECT_NE(s->message.find("1 of 3 object runs at or below 320"), std::string::npos) << s->message;
}

TEST(GripTuning, EqualExtremesOverlap) {
  // A threshold must be above every air peak and at or below every contact: 300 and 300 allow none.
  StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold({300}, {300});
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE(s->separated);
}

TEST(GripTuning, RefusesEmptySetsAndLoadsOutOfRange) {
  StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold({}, {400});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("air_peak_loads: expected at least one run"),
            std::string::npos);
  s = SuggestGripThreshold({100}, {400, 1024});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("object_contact_loads[1]: expected a load in [0, 1023], got "
                                      "1024"),
            std::string::npos)
      << s.status().message();
  s = SuggestGripThreshold({-1}, {400});
  ASSERT_FALSE(s.ok());
}

// Property: over random separated sets the threshold is strictly above every air peak, at or
// below every contact, the margins add up to the gap, and they differ by at most one.
TEST(GripTuning, RandomSeparatedSetsAlwaysSplitTheGap) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 20000; ++trial) {
    const int split = std::uniform_int_distribution<int>(0, 1022)(rng);
    const int gap = std::uniform_int_distribution<int>(1, 1023 - split)(rng);
    std::uniform_int_distribution<int> air_load(0, split), object_load(split + gap, 1023);
    std::vector<int> air(1 + trial % 7), object(1 + trial % 5);
    for (int& v : air) v = air_load(rng);
    for (int& v : object) v = object_load(rng);
    StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold(air, object);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE(s->separated);
    for (int v : air) ASSERT_LT(v, s->load_threshold);
    for (int v : object) ASSERT_GE(v, s->load_threshold);
    ASSERT_GE(s->load_threshold, 1);
    ASSERT_LE(s->load_threshold, 1023);
    ASSERT_EQ(s->air_margin + s->object_margin, s->object.min - s->air.max);
    ASSERT_LE(std::abs(s->air_margin - s->object_margin), 1);
  }
}

}  // namespace
}  // namespace armplan::grab
