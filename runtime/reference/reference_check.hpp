#pragma once
// Runs every case of a FlowMDM reference fixture folder (layout of
// shared/fixtures/flowmdm-reference: manifest.json, params/, cases/, diffusion/, metrics/)
// against this implementation. Used by `motion check-reference` and the parity tests.
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/model/flowmdm.hpp"

namespace anim::diffusion {

struct CheckItem {
  std::string group;   // case name, "diffusion", "metrics" or "buffers"
  std::string tensor;  // output / intermediate name
  double max_abs = 0;  // max |got - want| over the compared elements
  double max_rel = 0;  // max |got - want| / |want| (diffusion arrays)
  bool pass = false;
  std::string note;  // why it failed, or what was compared
};

// Every check of the folder; an error only if the folder itself is unusable (no manifest,
// bad params). Failed comparisons are items with pass=false.
Result<std::vector<CheckItem>> run_reference_checks(const std::string& dir);

// The fixture's model (config from manifest.json, weights from params/), in eval mode.
Result<model::FlowMDM> load_fixture_model(const std::string& dir);
// Guidance scale used by the fixture's CFG outputs.
Result<double> fixture_guidance(const std::string& dir);

}  // namespace anim::diffusion
