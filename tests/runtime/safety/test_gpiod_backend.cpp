// The libgpiod 1.6 backend builds and, where there is no GPIO hardware, fails in open() with a
// message that names the chip and says what to check. Where /dev/gpiochip* exists this test is
// skipped (it must not grab real lines).
#include <gtest/gtest.h>

#include <filesystem>

#include "runtime/safety/gpiod_backend.hpp"
#include "runtime/safety/safety_layer.hpp"

namespace anim::safety {
namespace {

bool have_gpio() {
  for (const auto& e : std::filesystem::directory_iterator("/dev")) {
    if (e.path().filename().string().rfind("gpiochip", 0) == 0) return true;
  }
  return false;
}

TEST(SafetyGpiod, OpenFailsClearlyWithoutHardware) {
  if (have_gpio()) GTEST_SKIP() << "/dev/gpiochip* present; not touching real hardware";
  GpiodEStopInput in("gpiochip0", 17);
  const Status st = in.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("gpiochip0"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("gpiodetect"), std::string::npos) << st.message();
  EXPECT_TRUE(in.stop_requested());  // unopened input = stop
  GpiodEnableOutput out("gpiochip7", 27);
  const Status so = out.open();
  ASSERT_FALSE(so.is_ok());
  EXPECT_NE(so.message().find("gpiochip7"), std::string::npos) << so.message();
  EXPECT_NE(in.describe().find("active-low"), std::string::npos);
}

TEST(SafetyGpiod, LayerOpenGpioReportsTheFailure) {
  if (have_gpio()) GTEST_SKIP() << "/dev/gpiochip* present";
  SafetyParams p;
  JointLimits j;
  j.name = "a";
  j.has_velocity_limits = j.has_acceleration_limits = j.has_jerk_limits = true;
  j.max_velocity = 1;
  j.max_acceleration = 1;
  j.max_jerk = 1;
  p.joints = {j};
  p.gpio.enabled = true;
  p.gpio.chip = "gpiochip0";
  p.gpio.estop_line = 1;
  p.gpio.enable_line = 2;
  SafetyLayer layer;
  ASSERT_TRUE(layer.configure(p).is_ok());
  const Status st = layer.open_gpio();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("e-stop input"), std::string::npos) << st.message();
  p.gpio.enabled = false;
  ASSERT_TRUE(layer.configure(p).is_ok());
  EXPECT_TRUE(layer.open_gpio().is_ok());  // disabled GPIO = nothing to open
}

}  // namespace
}  // namespace anim::safety
