#include "app/cli_args.h"

#include <gtest/gtest.h>

#include <climits>
#include <sstream>

namespace anyrig::app {
namespace {

const std::vector<OptionSpec> kSpecs = {
    {"--output", "-o", "OUT", "output"},
    {"--label", "", "TEXT", "label"},
    {"--loop", "", "", "a flag"},
};

TEST(CliArgsTest, ValuesFlagsAndRepeats) {
  auto parsed = ParseArgs(
      {"render", "a.bvh", "-o", "x.png", "--label=one", "--label", "two", "--loop", "b.bvh"}, 1,
      kSpecs);
  ASSERT_TRUE(parsed.ok()) << parsed.status().message();
  EXPECT_EQ(parsed->positional, (std::vector<std::string>{"a.bvh", "b.bvh"}));
  EXPECT_EQ(parsed->Get("--output"), "x.png");
  EXPECT_EQ(parsed->GetAll("--label"), (std::vector<std::string>{"one", "two"}));
  EXPECT_TRUE(parsed->Has("--loop"));
  EXPECT_FALSE(parsed->Has("--title"));
  EXPECT_EQ(parsed->Get("--title", "fallback"), "fallback");
}

TEST(CliArgsTest, ErrorsNameTheOption) {
  auto unknown = ParseArgs({"render", "--colour", "red"}, 1, kSpecs);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("--colour"), std::string::npos);
  EXPECT_FALSE(ParseArgs({"render", "-o"}, 1, kSpecs).ok());
  EXPECT_FALSE(ParseArgs({"render", "--loop=yes"}, 1, kSpecs).ok());
  auto help = ParseArgs({"render", "--help"}, 1, kSpecs);
  ASSERT_TRUE(help.ok());
  EXPECT_TRUE(help->help);
  auto dashdash = ParseArgs({"render", "--", "-odd.bvh"}, 1, kSpecs);
  ASSERT_TRUE(dashdash.ok());
  EXPECT_EQ(dashdash->positional.front(), "-odd.bvh");
  std::ostringstream out;
  PrintOptions(out, kSpecs);
  EXPECT_NE(out.str().find("-o, --output OUT"), std::string::npos);
}

TEST(CliArgsTest, NumbersMustBeWholeAndInRange) {
  double x = -1;
  EXPECT_TRUE(ParseNumber("2.5", &x));
  EXPECT_EQ(x, 2.5);
  EXPECT_TRUE(ParseNumber("-3e2", &x));
  EXPECT_EQ(x, -300);
  for (const char* bad : {"", "30fps", " 3", "3 ", "nan", "inf", "1e999", "0x"}) {
    x = 7;
    EXPECT_FALSE(ParseNumber(bad, &x)) << bad;
    EXPECT_EQ(x, 7) << "left alone on failure: " << bad;
  }
  int n = -1;
  EXPECT_TRUE(ParseInteger("12", 1, 64, &n));
  EXPECT_EQ(n, 12);
  for (const char* bad : {"", "2x", "2.0", " 2", "0", "65", "99999999999999999999"}) {
    n = 7;
    EXPECT_FALSE(ParseInteger(bad, 1, 64, &n)) << bad;
    EXPECT_EQ(n, 7) << bad;
  }
  long long big = 0;
  EXPECT_TRUE(ParseInteger("9000000000", 0LL, LLONG_MAX, &big));
  EXPECT_EQ(big, 9000000000LL);
}

}  // namespace
}  // namespace anyrig::app
