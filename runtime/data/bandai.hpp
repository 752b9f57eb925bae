#pragma once
// Bandai Namco Research motion dataset import: archive extraction, clip listing with labels, and
// per-clip features on the dataset's 21-joint skeleton (joint_Root, a constant zero joint in
// every file, is dropped; Hips is the root).
#include <Eigen/Geometry>
#include <iosfwd>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/bvh.hpp"

namespace anim::data {

struct BandaiClip {
  std::string path;         // .bvh file
  std::string name;         // file stem
  int dataset = 0;          // 1 or 2
  std::string raw_content;  // "wave-right-hand" (from the JSON + cfg labels, else the file name)
  std::string raw_style;
};

// The two archive names inside the data folder.
std::vector<std::string> bandai_archives(const std::string& data_dir);
// Extracts every archive with `tar -xJf` into work_dir (created if missing).
Status extract_archives(const std::string& data_dir, const std::string& work_dir,
                        std::ostream& progress);
// All clips under work_dir/*/data/*.bvh, sorted by name. Fails if a JSON label disagrees with
// the file name or a label is unknown to the phrase vocabulary.
Result<std::vector<BandaiClip>> list_clips(const std::string& work_dir);
// Parses "dataset-2_walk-turn-left_elderly_011" -> dataset 2, "walk-turn-left", "elderly".
bool parse_clip_name(const std::string& stem, int& dataset, std::string& content,
                     std::string& style);

// Converts a read Bandai motion to the feature skeleton: positions [T, 21, 3] and local rotations
// [T, 21]. Fails if the file's skeleton is not the Bandai one.
struct BandaiPose {
  int64_t frames = 0;
  std::vector<float> positions;
  std::vector<Eigen::Quaterniond> rotations;
  skeleton::Skeleton skeleton;  // 21 joints, this clip's offsets
};
Result<BandaiPose> bandai_pose(const skeleton::BvhMotion& motion, const std::string& name);

// BVH file -> features [T-1, 251] (bandai_layout), unnormalised.
Result<std::vector<float>> bandai_clip_features(const std::string& bvh_path, int64_t* frames_out,
                                                skeleton::Skeleton* skeleton_out);

}  // namespace anim::data
