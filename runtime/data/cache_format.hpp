#pragma once
// On-disk format of DIR/dataset.bin (internal to anim_data; MotionDataset is the public reader).
//
//   bytes 0..7    magic "ANIMDS01"
//   bytes 8..15   uint64 little-endian: length H of the text header
//   bytes 16..    text header (UTF-8 lines, tab-separated fields):
//                   version 1 | layout <name> | fps <n> | dim <F> | rows <N> | joints <J>
//                   joint <name> <parent> <ox> <oy> <oz>            (J lines, metres)
//                   clip <name> <content> <style> <dataset> <split> <held 0/1> <offset> <length>
//                        <raw_content> <raw_style>
//                   data_offset <byte offset, multiple of 64>
//   data_offset   float32 mean[F], float32 std[F], float32 features[N][F] (normalised)
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/skeleton/skeleton.hpp"

namespace anim::data::cache {

inline constexpr char kMagic[9] = "ANIMDS01";
inline constexpr const char* kFileName = "dataset.bin";

struct Header {
  std::string layout;
  int fps = 30;
  int64_t dim = 0;
  int64_t rows = 0;
  skeleton::Skeleton skeleton;
  std::vector<ClipInfo> clips;
  uint64_t data_offset = 0;
};

// Writes the file; `features` is [rows, dim] normalised.
Status write(const std::string& path, const Header& header, const std::vector<float>& mean,
             const std::vector<float>& std, const float* features);

// Parses the header from the first bytes of a mapped file (size = whole file size).
Result<Header> parse_header(const std::string& path, const unsigned char* data, size_t size);

}  // namespace anim::data::cache
