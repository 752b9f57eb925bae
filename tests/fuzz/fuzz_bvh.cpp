// libFuzzer target for the BVH parser: any input must give a motion or an error, never a crash,
// hang or sanitizer report. Parsed motions also go through FK and export/re-import.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  anim::skeleton::BvhReadOptions opt;
  opt.max_frames = 100000;  // keep single inputs cheap; the limit logic itself is still exercised
  opt.max_joints = 256;
  // 255 channel-less joints x 100000 frames took over a minute per input under ASan (a CI
  // timeout); the pose cap bounds that work.
  opt.max_poses = 200000;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto m = anim::skeleton::parse_bvh(text, "fuzz.bvh", opt);
  if (!m.ok()) return 0;
  const auto pos = anim::skeleton::world_positions(*m);
  if (m->frames * m->num_joints() <= 20000) {
    const std::string out = anim::skeleton::format_bvh(*m);
    auto again = anim::skeleton::parse_bvh(out, "fuzz-export.bvh", opt);
    if (!again.ok() || again->frames != m->frames || again->num_joints() != m->num_joints()) {
      __builtin_trap();  // export must always be readable by our own reader
    }
  }
  return 0;
}
