// Every YAML the project reads (rig profiles, joint-description overrides, feature statistics;
// the model configs in tests/tokenizer/config_test.cc) refuses hostile nesting and huge lines
// with an error naming the file and line, never a stack overflow or an exception.
#include "skeleton/yaml_error.h"

#include <gtest/gtest.h>

#include <string>

#include "skeleton/describer.h"
#include "skeleton/feature_stats.h"
#include "skeleton/rig_profile.h"

namespace anyrig {
namespace {

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// 100,000 levels of flow and of block nesting: yaml-cpp's recursion stops at 500.
std::string FlowNesting() { return "a: " + std::string(100000, '[') + std::string(100000, ']') + "\n"; }
std::string BlockNesting() {
  std::string s;
  for (int i = 0; i < 2000; ++i) s += std::string(i, ' ') + "- \n" + std::string(i + 1, ' ') + "a:\n";
  return s;
}

TEST(YamlBounds, DeepNestingIsAnErrorNamingTheFileAndLine) {
  for (const std::string& text : {FlowNesting(), BlockNesting()}) {
    auto profile = ParseRigProfile(text, "deep_profile.yaml");
    ASSERT_FALSE(profile.ok());
    EXPECT_TRUE(Contains(profile.status().message(), "deep_profile.yaml:")) << profile.status().message();
    EXPECT_TRUE(Contains(profile.status().message(), "nested more than 500 levels deep"))
        << profile.status().message();
    auto overrides = ReadDescriptionOverridesString(text, "deep.joints.yaml");
    ASSERT_FALSE(overrides.ok());
    EXPECT_TRUE(Contains(overrides.status().message(), "deep.joints.yaml:")) << overrides.status().message();
    EXPECT_TRUE(Contains(overrides.status().message(), "nested more than 500 levels deep"));
    auto stats = FeatureStatsFromYaml(text, "deep_stats.yaml");
    ASSERT_FALSE(stats.ok());
    EXPECT_TRUE(Contains(stats.status().message(), "nested more than 500 levels deep"))
        << stats.status().message();
  }
}

TEST(YamlBounds, NestingWithinTheBoundIsOnlyAWrongValue) {
  const std::string text = "a: " + std::string(100, '[') + std::string(100, ']') + "\n";
  auto profile = ParseRigProfile(text, "p.yaml");
  ASSERT_FALSE(profile.ok());
  EXPECT_FALSE(Contains(profile.status().message(), "nested")) << profile.status().message();
}

TEST(YamlBounds, AHundredMegabyteLineIsAnErrorWithTheTextCut) {
  // a 100 MB joint name in an override file: refused, and the message quotes at most a few
  // dozen of its bytes
  const std::string text = "format: anyrig-joint-descriptions\njoints:\n  " +
                           std::string(100 << 20, 'x') + ": a paw\n";
  auto overrides = ReadDescriptionOverridesString(text, "huge.joints.yaml");
  if (!overrides.ok()) {
    EXPECT_TRUE(Contains(overrides.status().message(), "huge.joints.yaml")) << overrides.status().message().substr(0, 300);
    EXPECT_LT(overrides.status().message().size(), 400u);
  } else {
    EXPECT_EQ(overrides->joints.size(), 1u);  // a correct result is the other allowed outcome
  }
  // a rig profile named by 10 MB and nothing else: read as it is (10 MB: yaml-cpp reads
  // 100 MB in about 15 s, once is enough for the suite)
  auto profile = ParseRigProfile("name: " + std::string(10 << 20, 'y') + "\n", "huge_profile.yaml");
  ASSERT_TRUE(profile.ok()) << profile.status().message().substr(0, 300);
  EXPECT_EQ(profile->name.size(), 10u << 20);
  // ... and a 10 MB number is refused, quoted in part
  auto number = ParseRigProfile("name: a\nheight: " + std::string(10 << 20, '7') + "x\n", "huge_profile.yaml");
  ASSERT_FALSE(number.ok());
  EXPECT_TRUE(Contains(number.status().message(), "huge_profile.yaml:2")) << number.status().message().substr(0, 300);
  EXPECT_LT(number.status().message().size(), 400u) << number.status().message().substr(0, 300);
}

}  // namespace
}  // namespace anyrig
