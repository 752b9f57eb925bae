// MotionDataset: memory-maps DIR/dataset.bin (read-only, shared), so loading takes milliseconds
// and several processes can share the page cache.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "runtime/data/cache_format.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/labels/phrases.hpp"

namespace anim::data {

struct MotionDataset::Impl {
  void* map = nullptr;
  size_t size = 0;
  cache::Header header;
  std::vector<float> mean, std;
  skeleton::FeatureLayout layout;
  const float* rows = nullptr;
  ~Impl() {
    if (map != nullptr && map != MAP_FAILED) munmap(map, size);
  }
};

MotionDataset::MotionDataset() : impl_(std::make_unique<Impl>()) {}
MotionDataset::~MotionDataset() = default;
MotionDataset::MotionDataset(MotionDataset&&) noexcept = default;
MotionDataset& MotionDataset::operator=(MotionDataset&&) noexcept = default;

Result<MotionDataset> MotionDataset::load(const std::string& dir) {
  const std::string path = dir + "/" + cache::kFileName;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return error(Errc::kNotFound, path + ": cannot open (" + std::strerror(errno) +
                                      "); build it with `motion dataset build --out " + dir + "`");
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || st.st_size <= 0) {
    ::close(fd);
    return error(Errc::kIoError, path + ": empty or unreadable");
  }
  MotionDataset ds;
  ds.impl_->size = static_cast<size_t>(st.st_size);
  ds.impl_->map = ::mmap(nullptr, ds.impl_->size, PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  if (ds.impl_->map == MAP_FAILED) {
    ds.impl_->map = nullptr;
    return error(Errc::kIoError, path + ": mmap failed (" + std::strerror(errno) + ")");
  }
  const auto* bytes = static_cast<const unsigned char*>(ds.impl_->map);
  auto h = cache::parse_header(path, bytes, ds.impl_->size);
  if (!h) return h.status();
  Impl& im = *ds.impl_;
  im.header = std::move(h).value();
  auto layout = skeleton::layout_by_name(im.header.layout);
  if (!layout) return error(Errc::kParseError, path + ": " + layout.message());
  im.layout = std::move(layout).value();
  if (im.layout.dim != im.header.dim || im.layout.num_joints != im.header.skeleton.num_joints()) {
    return error(Errc::kParseError, path + ": layout '" + im.header.layout + "' expects " +
                                        std::to_string(im.layout.dim) + " features, file has " +
                                        std::to_string(im.header.dim));
  }
  im.layout.skeleton = im.header.skeleton;
  const auto* floats = reinterpret_cast<const float*>(bytes + im.header.data_offset);
  const auto F = static_cast<size_t>(im.header.dim);
  im.mean.assign(floats, floats + F);
  im.std.assign(floats + F, floats + 2 * F);
  im.rows = floats + 2 * F;
  madvise(im.map, im.size, MADV_WILLNEED);
  return ds;
}

int64_t MotionDataset::feature_dim() const { return impl_->header.dim; }
int MotionDataset::fps() const { return impl_->header.fps; }
const std::vector<ClipInfo>& MotionDataset::clips() const { return impl_->header.clips; }
const float* MotionDataset::features(size_t clip) const {
  if (clip >= impl_->header.clips.size()) return nullptr;
  return impl_->rows + impl_->header.clips[clip].offset * impl_->header.dim;
}
int64_t MotionDataset::total_frames() const { return impl_->header.rows; }
const float* MotionDataset::all_features() const { return impl_->rows; }
const std::vector<float>& MotionDataset::mean() const { return impl_->mean; }
const std::vector<float>& MotionDataset::std() const { return impl_->std; }
const skeleton::Skeleton& MotionDataset::skeleton() const { return impl_->layout.skeleton; }
const skeleton::FeatureLayout& MotionDataset::layout() const { return impl_->layout; }

std::vector<std::string> MotionDataset::phrases(size_t clip) const {
  if (clip >= impl_->header.clips.size()) return {};
  const ClipInfo& c = impl_->header.clips[clip];
  return phrases_for(c.content, c.style);
}

std::vector<size_t> MotionDataset::clips_in_split(const std::string& split) const {
  std::vector<size_t> out;
  for (size_t i = 0; i < impl_->header.clips.size(); ++i) {
    if (impl_->header.clips[i].split == split) out.push_back(i);
  }
  return out;
}

}  // namespace anim::data
