#pragma once
// CURVE key files (docs/protocol.md "Security"): what `motionctl keygen` writes and what motiond,
// motionctl and the Python example read. Keys are Z85 text (40 characters for 32 bytes, as
// libzmq's ZMQ_CURVE_* options take them); generation, derivation and Z85 checks are libzmq's.
//
// One line grammar for all three kinds of file:
//   # a comment                      (also blank lines)
//   public-key = "<40 Z85 chars>"    [# comment]
//   secret-key = "<40 Z85 chars>"    [# comment]
// A secret key file holds one secret-key line (and, as keygen writes it, the matching
// public-key line, which is checked); a public key file one public-key line; an allowlist any
// number of public-key lines, so `cat client.pub >> clients.allow` adds a client. The quotes are
// required: '#' and '=' are Z85 characters, so a bare key could not be told from a comment.
//
// File contents are untrusted: errors name the file and line, never echo a key.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::zmqt {

inline constexpr size_t kZ85KeyChars = 40;
// Larger key files are refused unread (an allowlist of 10,000 keys is ~600 KB).
inline constexpr size_t kMaxKeyFileBytes = 1 << 20;

struct CurveKeyPair {
  std::string public_key;  // Z85
  std::string secret_key;  // Z85
};

// A fresh pair from libzmq (libsodium's generator).
Result<CurveKeyPair> generate_keypair();
// The public key of a Z85 secret key.
Result<std::string> public_key_of(std::string_view secret_z85);
// 40 Z85 characters that decode to 32 bytes and encode back to themselves.
bool is_z85_key(std::string_view s);

// Parsers of file text; `source` (the path) starts every error message.
Result<CurveKeyPair> parse_secret_key_text(std::string_view text, const std::string& source);
Result<std::string> parse_public_key_text(std::string_view text, const std::string& source);
// At least one key; duplicates are kept once, in file order.
Result<std::vector<std::string>> parse_allowlist_text(std::string_view text,
                                                      const std::string& source);

// The file readers. A secret key file must be a regular file with no group/other permission
// bits (0600 or stricter); otherwise the error names the file and `chmod 600`.
Result<CurveKeyPair> load_secret_key_file(const std::string& path);
Result<std::string> load_public_key_file(const std::string& path);
Result<std::vector<std::string>> load_allowlist_file(const std::string& path);

// Texts as keygen writes them (the readers above accept them).
std::string secret_key_text(const CurveKeyPair& kp);
std::string public_key_text(const std::string& public_z85);

// `motionctl keygen BASE`: BASE.key (secret + public, created 0600) and BASE.pub (0644). Existing
// files are refused unless `overwrite` (a replaced server key locks every client out).
Status write_keypair_files(const std::string& base, const CurveKeyPair& kp, bool overwrite);

}  // namespace anim::zmqt
