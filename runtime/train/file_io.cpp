#include "runtime/train/file_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace anim::train {

namespace fs = std::filesystem;

namespace {

Status io_error(const fs::path& p, const char* what, int err) {
  return error(Errc::kIoError, p.string() + ": " + what + ": " + std::strerror(err));
}

// File systems without fsync support (some FUSE and pseudo file systems) report EINVAL or
// EROFS: there is nothing more to make durable, so that is not a failed write.
bool fsync_ok(int fd) { return ::fsync(fd) == 0 || errno == EINVAL || errno == EROFS; }

}  // namespace

Status write_text_file(const fs::path& path, const std::string& text, bool sync) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return io_error(path, "cannot open for writing", errno);
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      return io_error(path, "write failed", err);
    }
    done += static_cast<size_t>(n);
  }
  if (sync && !fsync_ok(fd)) {
    const int err = errno;
    ::close(fd);
    return io_error(path, "fsync failed", err);
  }
  // close() can report a deferred write error (NFS, quotas).
  if (::close(fd) != 0 && errno != EINTR) return io_error(path, "close failed", errno);
  return Status::ok();
}

Status sync_path(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return io_error(path, "cannot open to sync", errno);
  const bool ok = fsync_ok(fd);
  const int err = errno;
  ::close(fd);
  if (!ok) return io_error(path, "fsync failed", err);
  return Status::ok();
}

Status sync_folder_files(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file())
      if (auto st = sync_path(e.path()); !st) return st;
  if (ec) return error(Errc::kIoError, dir.string() + ": cannot list: " + ec.message());
  return sync_path(dir);
}

Status write_text_durable(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  if (auto st = write_text_file(tmp, text, /*sync=*/true); !st) return st;
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec)
    return error(Errc::kIoError,
                 "cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  return sync_path(path.has_parent_path() ? path.parent_path() : fs::path("."));
}

}  // namespace anim::train
