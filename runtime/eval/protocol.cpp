#include "runtime/eval/protocol.hpp"

#include <algorithm>
#include <map>
#include <random>
#include <set>

#include "runtime/data/dataset.hpp"
#include "runtime/eval/json_io.hpp"
#include "runtime/labels/phrases.hpp"

namespace anim::eval {

bool is_periodic_action(const std::string& c) {
  static const std::set<std::string> k = {
      "walk",       "run",        "dash",  "walk backward",   "walk left",      "walk right",
      "turn left",  "turn right", "dance", "wave both hands", "wave left hand", "wave right hand",
      "say bye bye"};
  return k.count(c) > 0;
}

std::vector<std::string> Protocol::scenarios() const {
  std::vector<std::string> out;
  for (const auto& c : compositions) {
    if (std::find(out.begin(), out.end(), c.scenario) == out.end()) out.push_back(c.scenario);
  }
  return out;
}

namespace {

// Deterministic phrase choice; std::uniform_int_distribution is implementation-defined, so we
// use plain modulo of the engine output to keep the file identical across standard libraries.
size_t pick(std::mt19937_64& rng, size_t n) { return static_cast<size_t>(rng() % n); }

ProtocolSegment segment_from(const data::ClipInfo& c, int64_t frames, std::mt19937_64& rng) {
  const auto ph = data::phrases_for(c.content, c.style);
  ProtocolSegment s;
  s.text = ph.empty() ? c.content : ph[pick(rng, ph.size())];
  s.frames = frames;
  s.content = c.content;
  s.style = c.style;
  return s;
}

}  // namespace

Result<Protocol> make_protocol(const data::MotionDataset& ds, const MakeProtocolOptions& opt) {
  Protocol p;
  p.seed = opt.seed;
  p.fps = ds.fps();
  std::mt19937_64 rng(opt.seed);
  const auto& clips = ds.clips();
  std::vector<size_t> seen, held;
  for (size_t i : ds.clips_in_split("test")) {
    (clips[i].held_out_combo ? held : seen).push_back(i);
  }
  if (seen.empty())
    return error(Errc::kNotFound, "make-protocol: no test clips of seen (content, style) combos");
  if (held.empty())
    return error(Errc::kNotFound, "make-protocol: no test clips of held-out combos");
  auto clamp_len = [&](int64_t l) { return std::clamp(l, opt.min_frames, opt.max_frames); };
  int id = 0;
  for (const auto& [name, pool] : {std::pair{std::string("in-distribution"), &seen},
                                   std::pair{std::string("out-of-distribution"), &held}}) {
    for (int c = 0; c < opt.compositions_per_scenario; ++c) {
      Composition comp;
      comp.id = id++;
      comp.scenario = name;
      size_t prev = static_cast<size_t>(-1);
      for (int s = 0; s < opt.segments; ++s) {
        size_t ci = (*pool)[pick(rng, pool->size())];
        // Consecutive segments with the same label would hide the transition; redraw a few times.
        for (int k = 0;
             k < 8 && prev != static_cast<size_t>(-1) && clips[ci].content == clips[prev].content;
             ++k) {
          ci = (*pool)[pick(rng, pool->size())];
        }
        comp.segments.push_back(segment_from(clips[ci], clamp_len(clips[ci].length), rng));
        prev = ci;
      }
      p.compositions.push_back(std::move(comp));
    }
  }
  // Extrapolation: periodic (content, style) combos seen in training, each repeated.
  std::map<std::pair<std::string, std::string>, std::vector<int64_t>> combos;
  for (size_t i : ds.clips_in_split("train")) {
    if (is_periodic_action(clips[i].content))
      combos[{clips[i].content, clips[i].style}].push_back(clips[i].length);
  }
  std::vector<std::pair<std::string, std::string>> keys;
  for (const auto& kv : combos) keys.push_back(kv.first);
  // Spread over actions first (round robin over contents), so 32 slots cover every periodic action.
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> by_content;
  for (const auto& k : keys) by_content[k.first].push_back(k);
  std::vector<std::pair<std::string, std::string>> order;
  for (size_t round = 0; order.size() < keys.size(); ++round) {
    for (auto& [content, list] : by_content) {
      if (round < list.size()) order.push_back(list[round]);
    }
  }
  for (size_t e = 0; e < order.size() && static_cast<int>(e) < opt.extrapolation_actions; ++e) {
    auto lens = combos[order[e]];
    std::sort(lens.begin(), lens.end());
    // One cycle-ish unit: a short fixed length like the reference demo (34 frames for Babel);
    // a quarter of the median clip keeps a single gait cycle or wave inside a segment.
    const int64_t unit = clamp_len(std::max<int64_t>(opt.min_frames, lens[lens.size() / 2] / 4));
    data::ClipInfo ci;
    ci.content = order[e].first;
    ci.style = order[e].second;
    const ProtocolSegment seg = segment_from(ci, unit, rng);
    Composition comp;
    comp.id = id++;
    comp.scenario = "extrapolation";
    comp.segments.assign(static_cast<size_t>(opt.segments), seg);
    p.compositions.push_back(std::move(comp));
  }
  return p;
}

Status save_protocol(const std::string& path, const Protocol& p) {
  auto root = Json::object();
  root["version"] = p.version;
  root["seed"] = p.seed;
  root["fps"] = p.fps;
  root["transition_len"] = p.transition_len;
  root["note"] =
      "Generated by `motion eval make-protocol`; do not edit by hand (docs/evaluation.md).";
  auto arr = Json::array();
  for (const auto& c : p.compositions) {
    auto o = Json::object();
    o["id"] = c.id;
    o["scenario"] = c.scenario;
    auto lengths = Json::array(), text = Json::array(), content = Json::array(),
         style = Json::array();
    for (const auto& s : c.segments) {
      lengths.push_back(s.frames);
      text.push_back(s.text);
      content.push_back(s.content);
      style.push_back(s.style);
    }
    o["lengths"] = lengths;
    o["text"] = text;
    o["content"] = content;
    o["style"] = style;
    arr.push_back(o);
  }
  root["compositions"] = arr;
  return write_json_file(path, root);
}

Result<Protocol> load_protocol(const std::string& path) {
  auto v = read_json_file(path);
  if (!v) return v.status();
  if (!v->is_object()) return error(Errc::kParseError, path + ": top level must be an object");
  Protocol p;
  if (const auto* x = find(*v, "version"); x && x->is_string()) p.version = x->get<std::string>();
  if (const auto* x = find(*v, "seed"); x && x->is_number())
    p.seed = static_cast<uint64_t>(x->get<double>());
  if (const auto* x = find(*v, "fps"); x && x->is_number())
    p.fps = static_cast<int>(x->get<double>());
  if (const auto* x = find(*v, "transition_len"); x && x->is_number())
    p.transition_len = static_cast<int>(x->get<double>());
  if (p.transition_len < 4 || p.transition_len > 1000)
    return error(Errc::kParseError, path + ": bad transition_len");
  const auto* comps = find(*v, "compositions");
  if (!comps || !comps->is_array() || comps->size() == 0) {
    return error(Errc::kParseError, path + ": key 'compositions' missing or empty");
  }
  for (size_t i = 0; i < comps->size(); ++i) {
    const auto& c = comps->at(i);
    const std::string where = path + ": compositions[" + std::to_string(i) + "]";
    const auto* lengths = find(c, "lengths");
    const auto* text = find(c, "text");
    if (!lengths || !text || !lengths->is_array() || !text->is_array() ||
        lengths->size() != text->size() || lengths->size() == 0) {
      return error(Errc::kParseError,
                   where + ": needs 'lengths' and 'text' arrays of the same non-zero size");
    }
    Composition comp;
    comp.id = static_cast<int>(i);
    if (const auto* x = find(c, "id"); x && x->is_number())
      comp.id = static_cast<int>(x->get<double>());
    if (const auto* x = find(c, "scenario"); x && x->is_string())
      comp.scenario = x->get<std::string>();
    const auto* content = find(c, "content");
    const auto* style = find(c, "style");
    for (size_t s = 0; s < lengths->size(); ++s) {
      const auto& l = lengths->at(s);
      const auto& t = text->at(s);
      if (!l.is_number() || l.get<double>() < 1 || l.get<double>() > 10000 || !t.is_string()) {
        return error(Errc::kParseError, where + ": segment " + std::to_string(s) +
                                            " needs a length in 1..10000 and a text");
      }
      ProtocolSegment seg;
      seg.frames = static_cast<int64_t>(l.get<double>());
      seg.text = t.get<std::string>();
      if (content && content->is_array() && s < content->size() && content->at(s).is_string()) {
        seg.content = content->at(s).get<std::string>();
      }
      if (style && style->is_array() && s < style->size() && style->at(s).is_string()) {
        seg.style = style->at(s).get<std::string>();
      }
      comp.segments.push_back(seg);
    }
    p.compositions.push_back(std::move(comp));
  }
  return p;
}

}  // namespace anim::eval
