#pragma once
// Pictures of a composition in the spirit of FlowMDM's Fig. 6: a side-view overview with root and
// hand trajectories coloured by how far their jerk is from normal, a jerk timeline with the
// segment boundaries and captions, and key-frame panels. An optional second skeleton (robot link
// positions) is drawn beside the human for retarget pictures.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/render/image.hpp"

namespace anim::render {

// [T, J, 3] positions in metres, y up, with one parent per joint (-1 = root). An empty parents
// list draws joints as dots only.
struct Skeleton3 {
  std::vector<float> pos;
  int64_t T = 0;
  int64_t J = 0;
  std::vector<int> parents;
  std::vector<int> traced;  // joints whose trajectory is drawn (root, hands); empty = {0}
  // Explicit bone list (pairs of joint indices); when non-empty it is drawn instead of parents.
  std::vector<std::pair<int, int>> edges;
};

// Parents of the 22-joint SMPL / HumanML3D body (root, hips, spine, ...), hands are 20 and 21.
std::vector<int> smpl22_parents();

struct SheetOptions {
  std::vector<int64_t> boundaries;    // tau of each boundary (first frame of the next segment)
  std::vector<std::string> captions;  // one per segment (boundaries.size() + 1), may be empty
  double fps = 30.0;
  double j_avg = 0.016383045;  // m/frame^3; colour = |jerk - j_avg| / (deviation_scale * j_avg)
  double deviation_scale = 4.0;
  int keyframes = 16;
  int panels_per_row = 8;
  int panel_w = 150;
  int panel_h = 190;
  std::string title;
};

Status validate(const Skeleton3& s, const std::string& what);

Result<Image> render_sheet(const Skeleton3& human, const SheetOptions& opt,
                           const Skeleton3* robot = nullptr);

// One image per `stride` frames (side view, caption of the current segment, frame counter).
Status render_gif(const std::string& path, const Skeleton3& human, const SheetOptions& opt,
                  const Skeleton3* robot = nullptr, int stride = 2, int width = 360,
                  int height = 300);

}  // namespace anim::render
