#pragma once
// The fixed evaluation protocol (config/eval/protocol_v1.json): compositions of (text, frames)
// segments in two scenarios (in-distribution: (content, style) combos seen in training;
// out-of-distribution: held-out combos) plus an extrapolation set (one periodic action repeated).
// Generated deterministically from the dataset by make_protocol(), then committed and never
// regenerated silently (the file carries its version and seed).
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::data {
class MotionDataset;
}

namespace anim::eval {

struct ProtocolSegment {
  std::string text;
  int64_t frames = 0;
  std::string content;  // labels the text was made from (for accuracy)
  std::string style;
};

struct Composition {
  int id = 0;
  std::string scenario;  // "in-distribution", "out-of-distribution", "extrapolation"
  std::vector<ProtocolSegment> segments;
};

struct Protocol {
  std::string version = "protocol_v1";
  uint64_t seed = 0;
  int fps = 30;
  int transition_len = 30;
  std::vector<Composition> compositions;
  std::vector<std::string> scenarios() const;  // in file order, unique
};

struct MakeProtocolOptions {
  int compositions_per_scenario = 16;  // 32 in total over the two scenarios
  int segments = 32;
  int64_t min_frames = 30;
  int64_t max_frames = 200;
  int extrapolation_actions = 32;  // at most; limited by the periodic actions in the data
  uint64_t seed = 20240612;
};

Result<Protocol> make_protocol(const data::MotionDataset& ds, const MakeProtocolOptions& opt);
Status save_protocol(const std::string& path, const Protocol& p);
Result<Protocol> load_protocol(const std::string& path);

// The periodic actions used for extrapolation (those of our labels that repeat naturally).
bool is_periodic_action(const std::string& content);

}  // namespace anim::eval
