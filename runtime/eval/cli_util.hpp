#pragma once
// Small parsing helpers shared by the `motion eval` and `motion render` commands.
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::eval {

// "30,75,120" -> {30,75,120}; empty string -> {}. Errors name the bad item.
Result<std::vector<int64_t>> parse_int_list(const std::string& text, const std::string& what);
// "walk|wave" -> {"walk","wave"}.
std::vector<std::string> split(const std::string& text, char sep);

// j_avg of our own data from config/eval/constants.toml ([jerk] j_avg_m_per_frame3).
Result<double> load_own_j_avg(const std::string& constants_toml);

}  // namespace anim::eval
