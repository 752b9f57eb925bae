#pragma once
// Extracts a few dataset-1 clips from the shared archive into a temp folder once per test binary.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace anim::test {

inline const std::vector<std::string>& bandai_sample_clips() {
  static const std::vector<std::string> kClips = {
      "dataset-1_walk_normal_001", "dataset-1_bow_old_001", "dataset-1_walk-left_tired_001"};
  return kClips;
}

// Removes the extraction folder when the test process ends.
struct TempDirGuard {
  std::filesystem::path path;
  ~TempDirGuard() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

// Returns the folder holding <clip>.bvh files, or "" if the archive is unavailable.
inline std::string bandai_sample_dir() {
  static TempDirGuard guard;
  static const std::string dir = [] {
    const std::string archive = std::string(ANIM_SHARED_DIR) +
                                "/data/bandai-namco/Bandai-Namco-Research-Motiondataset-1.tar.xz";
    if (!std::filesystem::exists(archive)) return std::string();
    const auto tmp = std::filesystem::temp_directory_path() /
                     ("anim_bandai_sample_" + std::to_string(::getpid()));
    std::filesystem::create_directories(tmp);
    guard.path = tmp;
    std::string cmd = "tar -xJf '" + archive + "' -C '" + tmp.string() + "'";
    for (const auto& c : bandai_sample_clips()) {
      cmd += " Bandai-Namco-Research-Motiondataset-1/data/" + c + ".bvh";
    }
    if (std::system(cmd.c_str()) != 0) return std::string();
    return (tmp / "Bandai-Namco-Research-Motiondataset-1" / "data").string();
  }();
  return dir;
}

}  // namespace anim::test
