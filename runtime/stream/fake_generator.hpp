#pragma once
// Deterministic synthetic generator for tests and bring-up (clearly labelled "fake" in status
// and meta). A stick figure walks/turns/waves with a phase that continues from the last known
// frame, so windows join without jumps; a per-seed jitter makes every re-plan differ, which
// lets tests prove that committed frames are still never changed.
#include <memory>

#include "runtime/stream/window_generator.hpp"

namespace anim::stream {

struct FakeGeneratorParams {
  double fps = 30.0;
  double delay_ms_per_frame = 0.0;  // simulated compute cost (bench/tests of degradation)
};

std::unique_ptr<WindowGenerator> make_fake_generator(const FakeGeneratorParams& p = {});

// Actions the fake understands (a word of the text must be one of them).
const std::vector<std::string>& fake_actions();

}  // namespace anim::stream
