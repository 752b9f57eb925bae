#pragma once
// Where tests find the dataset cache: the one scripts/test.sh builds (<build>/dataset), else the
// developers' shared one (<source>/build/dataset). Tests that need it skip when neither exists.
#include <filesystem>
#include <string>

namespace anim::test {

inline std::string dataset_dir() {
  const std::string own = std::string(ANIM_BINARY_DIR) + "/dataset";
  if (std::filesystem::exists(own + "/READY")) return own;
  return std::string(ANIM_SOURCE_DIR) + "/build/dataset";
}

}  // namespace anim::test
