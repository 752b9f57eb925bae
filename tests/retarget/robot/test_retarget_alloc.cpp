// The per-frame retargeting step runs on the daemon's SCHED_FIFO publisher thread, where a malloc
// can block on the allocator's lock or fault in fresh pages: after warm-up it must not allocate.
// Allocations are counted by tests/support/malloc_counter.hpp (this executable replaces malloc).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "retarget/robot/retargeter.hpp"
#include "tests/support/malloc_counter.hpp"

namespace anim::retarget {
namespace {

using test::AllocationCounter;
using test::escape;
constexpr bool kCounting = test::kMallocCounting;
constexpr const char* kNoCounter = test::kNoMallocCounter;

TEST(RetargetAlloc, CounterSeesNewAndEigen) {
  if (!kCounting) GTEST_SKIP() << kNoCounter;
  volatile int n = 100;
  long count = 0;
  {
    AllocationCounter c;
    {
      std::vector<int> v(static_cast<size_t>(n));
      escape(v.data());
      Eigen::VectorXd x(n);
      escape(x.data());
      Eigen::MatrixXd m(n, n);
      escape(m.data());
    }
    count = c.stop();
  }
  EXPECT_EQ(count, 3);
}

// A walking, turning skeleton with the joints config/robots/g1.toml maps (human frame: y up,
// forward +z, left +x). The toes point down far enough at push-off to hold the ankle pitch on its
// limit, so the solver's active-set branch runs too.
std::vector<std::string> human_names() {
  return {"Hips",       "Spine",  "Chest",      "Neck",       "Head",   "UpperLeg_L", "LowerLeg_L",
          "Foot_L",     "Toes_L", "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R",     "UpperArm_L",
          "LowerArm_L", "Hand_L", "UpperArm_R", "LowerArm_R", "Hand_R"};
}

std::vector<float> human_frame(int k) {
  const double t = k / 30.0;
  const double w = 2.0 * M_PI;  // one stride per second
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX();
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(0.6 * std::sin(0.2 * w * t), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d hips(0.0, 0.95 + 0.02 * std::sin(2 * w * t), 0.8 * t);
  std::vector<Eigen::Vector3d> p;
  auto at = [&](const Eigen::Vector3d& offset) { return Eigen::Vector3d(hips + yaw * offset); };
  p.push_back(hips);
  p.push_back(at({0.0, 0.10, 0.0}));
  p.push_back(at({0.02 * std::sin(w * t), 0.30, 0.0}));
  p.push_back(at({0.0, 0.50, 0.02}));
  p.push_back(at({0.0, 0.65, 0.04}));
  const double phase = std::sin(w * t);
  for (double side : {1.0, -1.0}) {
    const double swing = side * phase;
    const Eigen::Matrix3d thigh = Eigen::AngleAxisd(-0.5 * swing, X).toRotationMatrix();
    const Eigen::Matrix3d shin =
        thigh * Eigen::AngleAxisd(0.1 + 0.7 * std::max(0.0, -swing), X).toRotationMatrix();
    const Eigen::Vector3d hip(0.1 * side, -0.05, 0.0);
    const Eigen::Vector3d knee = hip + thigh * Eigen::Vector3d(0, -0.42, 0);
    const Eigen::Vector3d foot = knee + shin * Eigen::Vector3d(0, -0.42, 0);
    const Eigen::Matrix3d sole =
        shin * Eigen::AngleAxisd(0.8 * std::max(0.0, -swing), X).toRotationMatrix();
    const Eigen::Vector3d toes = foot + sole * Eigen::Vector3d(0, -0.05, 0.12);
    for (const auto& v : {hip, knee, foot, toes}) p.push_back(at(v));
  }
  for (double side : {1.0, -1.0}) {
    const double raise = 1.4 * std::max(0.0, std::sin(0.3 * w * t + side));
    const Eigen::Matrix3d upper =
        Eigen::AngleAxisd(0.4 * side * phase - raise, X).toRotationMatrix() *
        Eigen::AngleAxisd(-0.2 * side, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Matrix3d lower = upper * Eigen::AngleAxisd(-0.6, X);
    const Eigen::Vector3d shoulder(0.18 * side, 0.45, 0.0);
    const Eigen::Vector3d elbow = shoulder + upper * Eigen::Vector3d(0, -0.28, 0);
    const Eigen::Vector3d hand = elbow + lower * Eigen::Vector3d(0, -0.25, 0);
    for (const auto& v : {shoulder, elbow, hand}) p.push_back(at(v));
  }
  std::vector<float> out;
  for (const auto& v : p)
    for (int a = 0; a < 3; ++a) out.push_back(static_cast<float>(v[a]));
  return out;
}

TEST(RetargetAlloc, SteadyStateStepDoesNotAllocateG1) {
  if (!kCounting) GTEST_SKIP() << kNoCounter;
  const std::string urdf = std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/g1_29dof.urdf";
  if (!std::filesystem::exists(urdf)) GTEST_SKIP() << "no G1 URDF at " << urdf;
  auto r = Retargeter::from_config_file(std::string(ANIM_SOURCE_DIR) + "/config/robots/g1.toml",
                                        human_names(), urdf);
  ASSERT_TRUE(r.ok()) << r.message();
  Retargeter& rt = **r;

  constexpr int kWarmup = 10, kFrames = 400, kAfterReset = 200;
  std::vector<std::vector<float>> frames;
  for (int k = 0; k < kWarmup + kFrames; ++k) frames.push_back(human_frame(k));
  ASSERT_EQ(frames[0].size(), human_names().size() * 3);

  // The daemon's call (runtime/engine/robot_path.cpp): float joints into a state it keeps.
  RobotState state;
  for (int k = 0; k < kWarmup; ++k)
    ASSERT_TRUE(rt.step(frames[static_cast<size_t>(k)].data(), state).is_ok());

  // Frames with a joint on a limit, to show the active-set branch was exercised.
  auto on_limit = [&] {
    for (int j = 0; j < rt.model().dof(); ++j) {
      const RobotJoint& jt = rt.model().joints()[static_cast<size_t>(j)];
      if (state.q[j] <= jt.lower || state.q[j] >= jt.upper) return 1;
    }
    return 0;
  };
  int failed = 0, limited = 0;
  long steady = 0, after_reset = 0;
  {
    AllocationCounter c;
    for (int k = kWarmup; k < kWarmup + kFrames; ++k) {
      failed += rt.step(frames[static_cast<size_t>(k)].data(), state).is_ok() ? 0 : 1;
      limited += on_limit();
    }
    steady = c.stop();
  }
  // reset() re-runs the first-frame path (auto scale, 200 iterations).
  rt.reset();
  {
    AllocationCounter c;
    for (int k = 0; k < kAfterReset; ++k)
      failed += rt.step(frames[static_cast<size_t>(k)].data(), state).is_ok() ? 0 : 1;
    after_reset = c.stop();
  }
  EXPECT_EQ(failed, 0);
  EXPECT_GT(limited, 0);
  EXPECT_EQ(steady, 0) << "allocations in " << kFrames << " steady-state frames ("
                       << static_cast<double>(steady) / kFrames << " per frame)";
  EXPECT_EQ(after_reset, 0) << "allocations in " << kAfterReset << " frames after reset()";
  ASSERT_EQ(state.q.size(), rt.model().dof());
  EXPECT_TRUE(state.q.allFinite() && state.qd.allFinite());
}

}  // namespace
}  // namespace anim::retarget
