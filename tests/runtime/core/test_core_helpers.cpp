#include <gtest/gtest.h>

#include <cmath>

#include "runtime/core/angles.hpp"
#include "runtime/core/strings.hpp"

TEST(CoreStrings, LowerIsAsciiOnly) {
  EXPECT_EQ(anim::lower("Walk FORWARD"), "walk forward");
  EXPECT_EQ(anim::lower("Xrotation"), "xrotation");
  EXPECT_EQ(anim::lower(""), "");
  EXPECT_EQ(anim::lower("\xC3\x84 1-2_Z"), "\xC3\x84 1-2_z");  // bytes >= 0x80 kept
}

TEST(CoreStrings, TrimRemovesBlanksAtBothEnds) {
  EXPECT_EQ(anim::trim("  wave right hand \t\r\n"), "wave right hand");
  EXPECT_EQ(anim::trim("a b"), "a b");
  EXPECT_EQ(anim::trim(" \t\r\n "), "");
  EXPECT_EQ(anim::trim(""), "");
  EXPECT_EQ(anim::trim("\vx\v"), "\vx\v");  // only space, tab, CR and LF count as blanks
}

TEST(CoreAngles, PiIsTheLibraryConstant) {
  EXPECT_EQ(anim::kPi, 3.14159265358979323846);
  EXPECT_EQ(anim::kPi, M_PI);
  EXPECT_EQ(anim::kDegToRad, 3.14159265358979323846 / 180.0);
  EXPECT_EQ(anim::kRadToDeg, 180.0 / 3.14159265358979323846);
}

TEST(CoreAngles, WrapPiIsHalfOpen) {
  EXPECT_DOUBLE_EQ(anim::wrap_pi(0.0), 0.0);
  EXPECT_DOUBLE_EQ(anim::wrap_pi(0.5), 0.5);
  EXPECT_DOUBLE_EQ(anim::wrap_pi(-0.5), -0.5);
  EXPECT_DOUBLE_EQ(anim::wrap_pi(anim::kPi), -anim::kPi);
  EXPECT_DOUBLE_EQ(anim::wrap_pi(-anim::kPi), -anim::kPi);
  EXPECT_NEAR(anim::wrap_pi(3 * anim::kPi / 2), -anim::kPi / 2, 1e-15);
  EXPECT_NEAR(anim::wrap_pi(-3 * anim::kPi / 2), anim::kPi / 2, 1e-15);
  EXPECT_NEAR(anim::wrap_pi(0.25 + 20 * anim::kPi), 0.25, 1e-13);
  for (double a = -50; a < 50; a += 0.37) {
    const double w = anim::wrap_pi(a);
    EXPECT_GE(w, -anim::kPi);
    EXPECT_LT(w, anim::kPi);
    EXPECT_NEAR(std::remainder(w - a, 2 * anim::kPi), 0.0, 1e-12);
  }
}
