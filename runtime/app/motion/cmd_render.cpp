// `motion render JOINTS.npy --out sheet.png [--gif anim.gif] ...`: pictures of a composition.
#include <iostream>
#include <string>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/eval/cli_util.hpp"
#include "runtime/eval/json_io.hpp"
#include "runtime/metrics/jerk.hpp"
#include "runtime/render/png.hpp"
#include "runtime/render/sheet.hpp"
#include "runtime/skeleton/features.hpp"

namespace {

using anim::eval::find;

struct RenderArgs {
  std::string joints, out, gif, boundaries, captions, parents, robot, robot_edges, title;
  double fps = 30.0;
  double j_avg = -1.0;
  int gif_stride = 2;
  int keyframes = 16;
};

constexpr anim::cli::Fail fail{"motion render"};

anim::render::Skeleton3 load_positions(const std::string& path) {
  auto a = anim::npy::read(path);
  if (!a) fail(a.message());
  if (a->shape.size() != 3 || a->shape[2] != 3 || a->shape[0] < 1 || a->shape[1] < 1) {
    fail(path + ": expected [T,J,3], got " + anim::npy::shape_to_string(a->shape));
  }
  anim::render::Skeleton3 s;
  s.T = a->shape[0];
  s.J = a->shape[1];
  s.pos = a->to_float();
  return s;
}

// A JSON list of parent indices ([-1,0,1,...]), a list of [a,b] edges, or {"parents": [...]} /
// {"edges": [[a,b],...]}.
void load_topology(const std::string& path, anim::render::Skeleton3& s) {
  auto v = anim::eval::read_json_file(path);
  if (!v) fail(v.message());
  const anim::eval::Json* list = &*v;
  if (v->is_object()) {
    list = find(*v, "edges");
    if (!list) list = find(*v, "parents");
    if (!list) fail(path + ": object needs a 'parents' or 'edges' key");
  }
  if (!list->is_array()) fail(path + ": expected a JSON array");
  for (size_t i = 0; i < list->size(); ++i) {
    const auto& x = list->at(i);
    if (x.is_number()) {
      s.parents.push_back(static_cast<int>(x.get<double>()));
    } else if (x.is_array() && x.size() == 2 && x.at(0).is_number() && x.at(1).is_number()) {
      s.edges.emplace_back(static_cast<int>(x.at(0).get<double>()),
                           static_cast<int>(x.at(1).get<double>()));
    } else {
      fail(path + ": item " + std::to_string(i) + " must be a parent index or an [a,b] edge");
    }
  }
}

void default_topology(anim::render::Skeleton3& s) {
  if (s.J == 22) {
    s.parents = anim::render::smpl22_parents();
    s.traced = {0, 20, 21};
    return;
  }
  const auto& bl = anim::skeleton::bandai_layout();
  if (s.J == bl.num_joints) {
    s.parents = bl.skeleton.parents;
    s.traced = {0};
    for (const char* n : {"Hand_L", "Hand_R"}) {
      const int i = bl.skeleton.index_of(n);
      if (i >= 0) s.traced.push_back(i);
    }
  }
}

void run(const RenderArgs& a) {
  auto human = load_positions(a.joints);
  if (!a.parents.empty()) {
    load_topology(a.parents, human);
    human.traced = {0};
  } else {
    default_topology(human);
  }
  anim::render::SheetOptions o;
  auto b = anim::eval::parse_int_list(a.boundaries, "--boundaries");
  if (!b) fail(b.message());
  o.boundaries = *b;
  for (int64_t tau : o.boundaries) {
    if (tau <= 0 || tau >= human.T)
      fail("--boundaries: " + std::to_string(tau) + " is outside 1.." +
           std::to_string(human.T - 1));
  }
  if (!a.captions.empty()) o.captions = anim::eval::split(a.captions, '|');
  o.fps = a.fps;
  o.keyframes = a.keyframes;
  o.title = a.title.empty() ? a.joints : a.title;
  if (a.j_avg > 0) {
    o.j_avg = a.j_avg;
  } else if (auto own = anim::eval::load_own_j_avg(std::string(ANIM_SOURCE_DIR) +
                                                   "/config/eval/constants.toml")) {
    o.j_avg = *own;
  }
  anim::render::Skeleton3 robot;
  const anim::render::Skeleton3* rp = nullptr;
  if (!a.robot.empty()) {
    robot = load_positions(a.robot);
    if (!a.robot_edges.empty()) load_topology(a.robot_edges, robot);
    robot.traced = {0};
    rp = &robot;
  }
  auto img = anim::render::render_sheet(human, o, rp);
  if (!img) fail(img.message());
  if (auto st = anim::render::write_png(a.out, *img); !st) fail(st.message());
  std::cout << "wrote " << a.out << " (" << img->width() << "x" << img->height() << ")\n";
  if (!a.gif.empty()) {
    if (auto st = anim::render::render_gif(a.gif, human, o, rp, a.gif_stride, rp ? 480 : 360, 300);
        !st)
      fail(st.message());
    std::cout << "wrote " << a.gif << "\n";
  }
}

void reg(CLI::App& app) {
  static RenderArgs a;
  auto* r = app.add_subcommand("render",
                               "Skeleton sheet (PNG) and animation (GIF) of a joints [T,J,3] .npy");
  r->add_option("JOINTS", a.joints, "joint positions [T,J,3] float32 metres, y up")->required();
  r->add_option("--out", a.out, "PNG sheet to write")->required();
  r->add_option("--gif", a.gif, "animated GIF to write");
  r->add_option("--boundaries", a.boundaries, "segment boundary frames, comma-separated");
  r->add_option("--captions", a.captions, "segment captions separated by '|'");
  r->add_option("--parents", a.parents,
                "JSON parents list or edge list (default: SMPL-22 / Bandai-21 by joint count)");
  r->add_option("--robot", a.robot,
                "second skeleton drawn beside the human: link positions [T,L,3] .npy");
  r->add_option("--robot-edges", a.robot_edges,
                "JSON parents or [[a,b],...] edges of the robot links");
  r->add_option("--fps", a.fps, "frame rate")->capture_default_str();
  r->add_option("--j-avg", a.j_avg,
                "jerk colour reference (m/frame^3); default config/eval/constants.toml");
  r->add_option("--gif-stride", a.gif_stride, "frames per GIF image")->capture_default_str();
  r->add_option("--keyframes", a.keyframes, "key-frame panels on the sheet")->capture_default_str();
  r->add_option("--title", a.title, "sheet title");
  r->callback([] { run(a); });
}

}  // namespace

ANIM_REGISTER_COMMAND("render", reg);
