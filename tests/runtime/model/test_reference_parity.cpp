// Parity against the authors' reference outputs (shared fixtures): every case, every tensor.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdio>
#include <set>

#include "runtime/reference/reference_check.hpp"

namespace {

const std::string kDir = std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference";

TEST(ReferenceParity, EveryFixtureTensorWithinTolerance) {
  at::set_num_threads(1);
  auto r = anim::diffusion::run_reference_checks(kDir);
  ASSERT_TRUE(r.ok()) << r.message();
  std::set<std::string> groups;
  for (const auto& it : *r) {
    groups.insert(it.group);
    std::printf("%-20s %-30s max_abs %.3e max_rel %.3e %s %s\n", it.group.c_str(),
                it.tensor.c_str(), it.max_abs, it.max_rel, it.pass ? "PASS" : "FAIL",
                it.note.c_str());
    EXPECT_TRUE(it.pass) << it.group << "/" << it.tensor << " max_abs " << it.max_abs << " "
                         << it.note;
  }
  // Every case of the public set must have been exercised, plus schedule and metrics.
  for (const char* g : {"ape", "rpe", "uncond", "single", "batch2_train_masks", "switch_boundary",
                        "diffusion", "metrics", "buffers"})
    EXPECT_TRUE(groups.count(g)) << "no checks ran for " << g;
  EXPECT_GE(r->size(), 40u);
}

}  // namespace
