// Quoting file bytes in error messages: readable text stays, everything else is \xNN.
#include "skeleton/escape.h"

#include <gtest/gtest.h>

namespace anyrig {
namespace {

TEST(EscapeForMessage, KeepsPrintableTextAndUtf8) {
  EXPECT_EQ(EscapeForMessage("LeftUpLeg_01"), "LeftUpLeg_01");
  EXPECT_EQ(EscapeForMessage("Oberarm_\xC3\x9C \xE8\x85\x95"), "Oberarm_\xC3\x9C \xE8\x85\x95");
}

TEST(EscapeForMessage, EscapesControlsAndBrokenUtf8) {
  EXPECT_EQ(EscapeForMessage("\x1b[31mred"), "\\x1b[31mred");
  EXPECT_EQ(EscapeForMessage(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(EscapeForMessage("\xff\xfe"), "\\xff\\xfe");
  EXPECT_EQ(EscapeForMessage("tab\there\x7f"), "tab\\x09here\\x7f");
  EXPECT_EQ(EscapeForMessage("\xE8\x85"), "\\xe8\\x85");          // truncated sequence
  EXPECT_EQ(EscapeForMessage("\xC0\xAF"), "\\xc0\\xaf");          // overlong form
}

TEST(EscapeForMessage, CutsLongText) {
  EXPECT_EQ(EscapeForMessage(std::string(100, 'x'), 5), "xxxxx...");
  EXPECT_EQ(EscapeForMessage("short", 5), "short");
}

}  // namespace
}  // namespace anyrig
