// Split assignment and the dataset summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "runtime/data/dataset.hpp"

namespace anim::data {
namespace {

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

std::vector<std::pair<std::string, std::string>> default_held_out_combos() {
  // Each content and each style stays well represented in training through its other
  // combinations, so these measure composition of seen parts (see docs/data.md).
  return {
      {"wave right hand", "elderly"},
      {"raise left hand", "feminine"},
      {"turn left", "exhausted"},
      {"run", "youthful"},
      {"wave both hands", "masculine"},
      {"raise both hands", "active"},
      {"walk", "happy"},
  };
}

void assign_splits(std::vector<ClipInfo>& clips, const BuildOptions& options) {
  const auto held = options.held_out.empty() ? default_held_out_combos() : options.held_out;
  std::set<std::pair<std::string, std::string>> held_set(held.begin(), held.end());
  // Group the remaining clips by content; order inside a group by a seeded hash of the name, so
  // the assignment depends only on the seed and the clip names (not on file-system order).
  std::map<std::string, std::vector<size_t>> by_content;
  for (size_t i = 0; i < clips.size(); ++i) {
    ClipInfo& c = clips[i];
    c.held_out_combo = held_set.count({c.content, c.style}) > 0;
    if (c.held_out_combo) {
      c.split = "test";
    } else {
      by_content[c.content].push_back(i);
    }
  }
  for (auto& [content, idx] : by_content) {
    std::vector<std::pair<uint64_t, size_t>> keyed;
    for (size_t i : idx) keyed.emplace_back(splitmix64(options.seed ^ fnv1a(clips[i].name)), i);
    std::sort(keyed.begin(), keyed.end());
    const auto n = static_cast<int64_t>(keyed.size());
    auto n_test =
        static_cast<int64_t>(std::llround(static_cast<double>(n) * options.test_fraction));
    auto n_val = static_cast<int64_t>(std::llround(static_cast<double>(n) * options.val_fraction));
    if (n >= 3) {
      n_test = std::max<int64_t>(n_test, options.test_fraction > 0 ? 1 : 0);
      n_val = std::max<int64_t>(n_val, options.val_fraction > 0 ? 1 : 0);
    }
    n_test = std::min(n_test, std::max<int64_t>(0, n - 1));
    n_val = std::min(n_val, std::max<int64_t>(0, n - 1 - n_test));
    for (int64_t k = 0; k < n; ++k) {
      ClipInfo& c = clips[keyed[static_cast<size_t>(k)].second];
      c.split = k < n_test ? "test" : k < n_test + n_val ? "val" : "train";
    }
  }
}

std::string summarize(const std::vector<ClipInfo>& clips, int fps) {
  std::ostringstream o;
  int64_t frames = 0;
  struct Count {
    int64_t clips = 0, frames = 0;
  };
  std::map<std::string, Count> per_content, per_style, per_split;
  std::map<std::string, std::map<std::string, int64_t>> content_split, style_split;
  std::set<std::pair<std::string, std::string>> held;
  for (const auto& c : clips) {
    frames += c.length;
    for (auto* m : {&per_content[c.content], &per_style[c.style], &per_split[c.split]}) {
      ++m->clips;
      m->frames += c.length;
    }
    ++content_split[c.content][c.split];
    ++style_split[c.style][c.split];
    if (c.held_out_combo) held.insert({c.content, c.style});
  }
  const double hours = fps > 0 ? static_cast<double>(frames) / fps / 3600.0 : 0.0;
  char buf[256];
  std::snprintf(buf, sizeof buf, "clips %zu, frames %lld (feature frames at %d fps), hours %.3f\n",
                clips.size(), static_cast<long long>(frames), fps, hours);
  o << buf;
  auto table = [&](const char* title, const std::map<std::string, Count>& m,
                   std::map<std::string, std::map<std::string, int64_t>>* splits) {
    o << title << ":\n";
    for (const auto& [k, v] : m) {
      std::snprintf(buf, sizeof buf, "  %-18s clips %5lld  frames %7lld", k.c_str(),
                    static_cast<long long>(v.clips), static_cast<long long>(v.frames));
      o << buf;
      if (splits) {
        const auto& s = (*splits)[k];
        auto get = [&](const char* n) {
          auto it = s.find(n);
          return it == s.end() ? 0LL : static_cast<long long>(it->second);
        };
        std::snprintf(buf, sizeof buf, "  (train %lld, val %lld, test %lld)", get("train"),
                      get("val"), get("test"));
        o << buf;
      }
      o << "\n";
    }
  };
  table("per split", per_split, nullptr);
  table("per content", per_content, &content_split);
  table("per style", per_style, &style_split);
  o << "held-out (content, style) combinations (all clips in test):\n";
  for (const auto& [c, s] : held) {
    int64_t n = 0;
    for (const auto& clip : clips) n += (clip.content == c && clip.style == s) ? 1 : 0;
    o << "  " << c << " / " << s << ": " << n << " clips\n";
  }
  return o.str();
}

}  // namespace anim::data
