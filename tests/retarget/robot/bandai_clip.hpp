#pragma once
// Test helper: extracts one Bandai-Namco clip from the shared (read-only) tarball into a private
// temporary folder and returns its world joint positions. The data never enters the repo.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

namespace anim::test {

struct Clip {
  std::vector<std::string> names;
  std::vector<float> positions;  // [frames, J, 3], metres, y up
  int frames = 0;
  double fps = 30.0;
  skeleton::BvhMotion motion;
};

inline std::string extract_bandai(const std::string& clip) {
  const std::string tarball = std::string(ANIM_SHARED_DIR) +
                              "/data/bandai-namco/Bandai-Namco-Research-Motiondataset-1.tar.xz";
  if (!std::filesystem::exists(tarball)) return "";
  char tmpl[] = "/tmp/anim_bandai_XXXXXX";
  const char* dir = mkdtemp(tmpl);
  if (!dir) return "";
  const std::string member = "Bandai-Namco-Research-Motiondataset-1/data/" + clip + ".bvh";
  const std::string cmd = "tar -xJf '" + tarball + "' -C '" + dir + "' '" + member + "'";
  if (std::system(cmd.c_str()) != 0) return "";
  return std::string(dir) + "/" + member;
}

// Returns false (and records a failure) when the clip cannot be read.
inline bool load_bandai(const std::string& clip, Clip& out) {
  const std::string path = extract_bandai(clip);
  if (path.empty()) {
    ADD_FAILURE() << "cannot extract " << clip << " from the shared Bandai tarball";
    return false;
  }
  auto m = skeleton::read_bvh(path, 0.01);
  std::filesystem::remove_all(
      std::filesystem::path(path).parent_path().parent_path().parent_path());
  if (!m) {
    ADD_FAILURE() << m.message();
    return false;
  }
  out.motion = std::move(*m);
  out.names = out.motion.skeleton.names;
  out.positions = skeleton::world_positions(out.motion);
  out.frames = static_cast<int>(out.motion.frames);
  out.fps = out.motion.fps();
  return true;
}

}  // namespace anim::test
