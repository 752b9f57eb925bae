#pragma once
// Small-file writes for checkpoints and run folders. A few KB stay in a stream's buffer until it
// is closed, so a full disk or quota only shows at close (or at fsync, on network and quota
// file systems); these helpers check there and name the file.
#include <filesystem>
#include <string>

#include "runtime/core/status.hpp"

namespace anim::train {

// Writes `text` to `path` (created or truncated). `sync`: fsync before returning.
Status write_text_file(const std::filesystem::path& path, const std::string& text,
                       bool sync = false);
// path.tmp, fsync, rename onto `path`, fsync of the folder: `path` is the old or the new text,
// never a partial one, also after a power cut.
Status write_text_durable(const std::filesystem::path& path, const std::string& text);
// fsync of a file or folder (folders: so a rename in them survives a crash).
Status sync_path(const std::filesystem::path& path);
// fsync of every regular file directly in `dir`, then of `dir`.
Status sync_folder_files(const std::filesystem::path& dir);

}  // namespace anim::train
