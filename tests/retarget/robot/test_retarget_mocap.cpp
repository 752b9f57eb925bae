// Retargeting real mocap clips to the G1 29-DoF, the H1 and our default humanoid: position error
// of the mapped links stays bounded, and the robot trajectories are no rougher than the human
// motion they follow (docs/retarget.md, "Quality").
#include <gtest/gtest.h>

#include <iostream>

#include "retarget/robot/quality.hpp"
#include "retarget/robot/retargeter.hpp"
#include "tests/retarget/robot/bandai_clip.hpp"

namespace anim::retarget {
namespace {

struct Case {
  const char* config;
  const char* clip;
  double max_mean_error;  // metres
};

class MocapRetarget : public ::testing::TestWithParam<Case> {};

TEST_P(MocapRetarget, ErrorBoundedAndNoAddedJitter) {
  const Case& c = GetParam();
  test::Clip clip;
  ASSERT_TRUE(test::load_bandai(c.clip, clip));
  auto r = Retargeter::from_config_file(std::string(ANIM_SOURCE_DIR) + "/" + c.config, clip.names);
  ASSERT_TRUE(r.ok()) << r.message();
  Retargeter& rt = **r;
  QualityAccumulator acc;
  const size_t J = clip.names.size();
  for (int f = 0; f < clip.frames; ++f) {
    auto s = rt.step(clip.positions.data() + static_cast<size_t>(f) * J * 3);
    ASSERT_TRUE(s.ok()) << s.message();
    for (int j = 0; j < rt.model().dof(); ++j) {
      const auto& jt = rt.model().joints()[static_cast<size_t>(j)];
      ASSERT_GE(s->q[j], jt.lower - 1e-9) << jt.name;
      ASSERT_LE(s->q[j], jt.upper + 1e-9) << jt.name;
    }
    acc.add(rt, *s);
  }
  const QualityReport q = acc.finish(clip.fps);
  std::cout << c.config << " / " << c.clip << " (scale " << rt.scale() << ")\n" << format_report(q);
  EXPECT_LT(q.mean_position_error, c.max_mean_error);
  EXPECT_GT(q.task_jerk_human, 0.0);
  EXPECT_LE(q.task_jerk_ratio, 1.0);
  EXPECT_LE(q.roughness_ratio, 1.0);
}

INSTANTIATE_TEST_SUITE_P(
    Clips, MocapRetarget,
    ::testing::Values(
        Case{"config/robots/g1.toml", "dataset-1_walk_normal_001", 0.06},
        Case{"config/robots/g1.toml", "dataset-1_run_masculinity_001", 0.06},
        Case{"config/robots/g1.toml", "dataset-1_bye_active_001", 0.06},
        Case{"config/robots/h1.toml", "dataset-1_walk_normal_001", 0.06},
        Case{"config/robots/h1.toml", "dataset-1_dash_proud_001", 0.06},
        Case{"config/robots/default_humanoid.toml", "dataset-1_walk_normal_001", 0.06},
        Case{"config/robots/default_humanoid.toml", "dataset-1_dash_proud_001", 0.06}));

}  // namespace
}  // namespace anim::retarget
