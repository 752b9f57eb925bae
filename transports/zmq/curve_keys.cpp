#include "transports/zmq/curve_keys.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.h>

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <set>

namespace anim::zmqt {
namespace {

constexpr std::string_view kPublicName = "public-key";
constexpr std::string_view kSecretName = "secret-key";

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

struct KeyLine {
  bool secret = false;
  std::string key;
};

// One non-comment line. Error texts describe the problem and never quote the line: it may be
// a secret pasted in the wrong place.
Result<KeyLine> parse_line(std::string_view line, const std::string& where) {
  std::string_view s = trim(line);
  KeyLine k;
  if (s.substr(0, kPublicName.size()) == kPublicName) {
    s.remove_prefix(kPublicName.size());
  } else if (s.substr(0, kSecretName.size()) == kSecretName) {
    s.remove_prefix(kSecretName.size());
    k.secret = true;
  } else {
    return error(Errc::kParseError, where +
                                        ": expected a comment (#) or a line public-key = \"...\" "
                                        "or secret-key = \"...\"");
  }
  s = trim(s);
  if (s.empty() || s.front() != '=')
    return error(Errc::kParseError, where + ": expected '=' after the key name");
  s = trim(s.substr(1));
  if (s.empty() || s.front() != '"')
    return error(Errc::kParseError, where + ": the key must be in double quotes");
  s.remove_prefix(1);
  const size_t close = s.find('"');
  if (close == std::string_view::npos)
    return error(Errc::kParseError, where + ": no closing double quote");
  const std::string_view key = s.substr(0, close);
  const std::string_view rest = trim(s.substr(close + 1));
  if (!rest.empty() && rest.front() != '#')
    return error(Errc::kParseError,
                 where + ": unexpected text after the key (comments start with #)");
  if (key.size() != kZ85KeyChars)
    return error(Errc::kParseError, where + ": a key is " + std::to_string(kZ85KeyChars) +
                                        " Z85 characters, this one has " +
                                        std::to_string(key.size()));
  if (!is_z85_key(key))
    return error(Errc::kParseError, where + ": not a Z85-encoded key (invalid characters)");
  k.key = std::string(key);
  return k;
}

// Every key line of a file, in order.
struct Parsed {
  std::vector<KeyLine> keys;
  std::vector<size_t> lines;  // line number of each
};

Result<Parsed> parse_all(std::string_view text, const std::string& source) {
  if (text.size() > kMaxKeyFileBytes)
    return error(Errc::kOutOfRange, source + ": larger than " + std::to_string(kMaxKeyFileBytes) +
                                        " bytes, not a key file");
  Parsed p;
  size_t line_no = 0;
  while (!text.empty()) {
    ++line_no;
    const size_t nl = text.find('\n');
    const std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    auto k = parse_line(t, source + ":" + std::to_string(line_no));
    if (!k) return k.status();
    p.keys.push_back(std::move(*k));
    p.lines.push_back(line_no);
  }
  return p;
}

Result<std::string> read_file(const std::string& path, bool secret) {
  // O_NOFOLLOW is not used: a symlink to a 0600 file is a normal way to deploy keys. The mode
  // is checked on the opened file, not on the name, so it cannot change in between.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return error(Errc::kNotFound, path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return error(Errc::kInvalidArgument, path + ": not a regular file");
  }
  if (secret && (st.st_mode & 077) != 0) {
    ::close(fd);
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return error(Errc::kInvalidArgument,
                 path + ": mode " + mode +
                     " lets other users read this CURVE secret key; refusing to use it. Run: "
                     "chmod 600 " +
                     path);
  }
  if (static_cast<uint64_t>(st.st_size) > kMaxKeyFileBytes) {
    ::close(fd);
    return error(Errc::kOutOfRange, path + ": larger than " + std::to_string(kMaxKeyFileBytes) +
                                        " bytes, not a key file");
  }
  std::string data;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      return error(Errc::kIoError, path + ": read failed: " + std::strerror(e));
    }
    if (n == 0) break;
    data.append(buf, static_cast<size_t>(n));
    if (data.size() > kMaxKeyFileBytes) break;  // grew while read: parse_all refuses it
  }
  ::close(fd);
  return data;
}

Status write_file(const std::string& path, const std::string& text, mode_t mode, bool overwrite) {
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | O_NOFOLLOW | (overwrite ? O_TRUNC : O_EXCL);
  const int fd = ::open(path.c_str(), flags, mode);
  if (fd < 0) {
    if (errno == EEXIST)
      return error(Errc::kInvalidArgument,
                   path +
                       ": exists; refusing to replace a key (clients holding the old key would "
                       "be locked out). Use --force to replace it");
    return error(Errc::kIoError, path + ": cannot create: " + std::strerror(errno));
  }
  // An overwritten file keeps its old mode; the umask may only have narrowed a new one.
  if (::fchmod(fd, mode) != 0) {
    const int e = errno;
    ::close(fd);
    return error(Errc::kIoError, path + ": chmod failed: " + std::strerror(e));
  }
  size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::write(fd, text.data() + off, text.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      return error(Errc::kIoError, path + ": write failed: " + std::strerror(e));
    }
    off += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0)
    return error(Errc::kIoError, path + ": write failed: " + std::strerror(errno));
  return Status::ok();
}

}  // namespace

bool is_z85_key(std::string_view s) {
  if (s.size() != kZ85KeyChars) return false;
  char in[kZ85KeyChars + 1];
  std::memcpy(in, s.data(), kZ85KeyChars);
  in[kZ85KeyChars] = '\0';
  std::array<uint8_t, 32> bin{};
  if (zmq_z85_decode(bin.data(), in) == nullptr) return false;
  // A 5-character group can spell a value above 2^32 that the decoder wraps; only a key that
  // encodes back to the same text is the key it looks like.
  char out[kZ85KeyChars + 1];
  if (zmq_z85_encode(out, bin.data(), bin.size()) == nullptr) return false;
  return std::memcmp(in, out, kZ85KeyChars) == 0;
}

Result<CurveKeyPair> generate_keypair() {
  char pub[kZ85KeyChars + 1], sec[kZ85KeyChars + 1];
  if (zmq_curve_keypair(pub, sec) != 0)
    return error(Errc::kUnsupported, std::string("zmq_curve_keypair: ") +
                                         zmq_strerror(zmq_errno()) +
                                         " (libzmq built without CURVE?)");
  CurveKeyPair kp{pub, sec};
  std::memset(sec, 0, sizeof sec);
  return kp;
}

Result<std::string> public_key_of(std::string_view secret_z85) {
  if (!is_z85_key(secret_z85)) return error(Errc::kInvalidArgument, "not a Z85 secret key");
  char sec[kZ85KeyChars + 1], pub[kZ85KeyChars + 1];
  std::memcpy(sec, secret_z85.data(), kZ85KeyChars);
  sec[kZ85KeyChars] = '\0';
  const int rc = zmq_curve_public(pub, sec);
  std::memset(sec, 0, sizeof sec);
  if (rc != 0)
    return error(Errc::kUnsupported, std::string("zmq_curve_public: ") + zmq_strerror(zmq_errno()));
  return std::string(pub);
}

Result<CurveKeyPair> parse_secret_key_text(std::string_view text, const std::string& source) {
  auto p = parse_all(text, source);
  if (!p) return p.status();
  CurveKeyPair kp;
  size_t public_line = 0;
  for (size_t i = 0; i < p->keys.size(); ++i) {
    const KeyLine& k = p->keys[i];
    const std::string where = source + ":" + std::to_string(p->lines[i]);
    std::string& slot = k.secret ? kp.secret_key : kp.public_key;
    if (!slot.empty())
      return error(Errc::kParseError, where + ": a second " +
                                          std::string(k.secret ? kSecretName : kPublicName) +
                                          " line (a secret key file holds one key pair)");
    slot = k.key;
    if (!k.secret) public_line = p->lines[i];
  }
  if (kp.secret_key.empty())
    return error(Errc::kParseError,
                 source +
                     ": no secret-key line (is this a public key file? the secret is the "
                     ".key file motionctl keygen wrote)");
  auto derived = public_key_of(kp.secret_key);
  if (!derived) return error(derived.status().code(), source + ": " + derived.message());
  if (!kp.public_key.empty() && kp.public_key != *derived)
    return error(Errc::kInvalidArgument,
                 source + ":" + std::to_string(public_line) +
                     ": public-key does not belong to the secret-key of this file");
  kp.public_key = *derived;
  return kp;
}

Result<std::string> parse_public_key_text(std::string_view text, const std::string& source) {
  auto p = parse_all(text, source);
  if (!p) return p.status();
  std::string key;
  for (size_t i = 0; i < p->keys.size(); ++i) {
    const std::string where = source + ":" + std::to_string(p->lines[i]);
    if (p->keys[i].secret)
      return error(Errc::kInvalidArgument,
                   where +
                       ": a secret-key line in a public key file; use the .pub file (and "
                       "treat this secret as leaked if the file was shared)");
    if (!key.empty())
      return error(Errc::kParseError, where + ": a second public-key line (one key per file)");
    key = p->keys[i].key;
  }
  if (key.empty()) return error(Errc::kParseError, source + ": no public-key line");
  return key;
}

Result<std::vector<std::string>> parse_allowlist_text(std::string_view text,
                                                      const std::string& source) {
  auto p = parse_all(text, source);
  if (!p) return p.status();
  std::vector<std::string> keys;
  std::set<std::string> seen;
  for (size_t i = 0; i < p->keys.size(); ++i) {
    if (p->keys[i].secret)
      return error(Errc::kInvalidArgument,
                   source + ":" + std::to_string(p->lines[i]) +
                       ": a secret-key line in the client allowlist; it takes the clients' "
                       "public keys (their .pub files)");
    if (seen.insert(p->keys[i].key).second) keys.push_back(p->keys[i].key);
  }
  if (keys.empty())
    return error(Errc::kParseError,
                 source + ": no public-key line; an empty allowlist would refuse every client");
  return keys;
}

Result<CurveKeyPair> load_secret_key_file(const std::string& path) {
  auto t = read_file(path, true);
  if (!t) return t.status();
  auto kp = parse_secret_key_text(*t, path);
  std::fill(t->begin(), t->end(), '\0');
  return kp;
}

Result<std::string> load_public_key_file(const std::string& path) {
  auto t = read_file(path, false);
  if (!t) return t.status();
  return parse_public_key_text(*t, path);
}

Result<std::vector<std::string>> load_allowlist_file(const std::string& path) {
  auto t = read_file(path, false);
  if (!t) return t.status();
  return parse_allowlist_text(*t, path);
}

std::string secret_key_text(const CurveKeyPair& kp) {
  return "# flowmotion CURVE secret key (motionctl keygen). Keep it private: mode 0600, never\n"
         "# copied off this machine. The public key below is the one to hand out.\n"
         "public-key = \"" +
         kp.public_key + "\"\nsecret-key = \"" + kp.secret_key + "\"\n";
}

std::string public_key_text(const std::string& public_z85) {
  return "# flowmotion CURVE public key (motionctl keygen): for a server, what clients pass as\n"
         "# --server-key; for a client, a line to append to the server's allowlist.\n"
         "public-key = \"" +
         public_z85 + "\"\n";
}

Status write_keypair_files(const std::string& base, const CurveKeyPair& kp, bool overwrite) {
  if (!is_z85_key(kp.public_key) || !is_z85_key(kp.secret_key))
    return error(Errc::kInvalidArgument, "keygen: not a Z85 key pair");
  const std::string sec = base + ".key", pub = base + ".pub";
  // Both refused before either is written: a new .key beside an old .pub would not match.
  if (!overwrite) {
    for (const std::string& f : {sec, pub}) {
      struct stat st {};
      if (::lstat(f.c_str(), &st) == 0)
        return error(Errc::kInvalidArgument,
                     f + ": exists; refusing to replace a key (clients holding the old key "
                         "would be locked out). Use --force to replace it");
    }
  }
  std::string text = secret_key_text(kp);
  Status s = write_file(sec, text, 0600, overwrite);
  std::fill(text.begin(), text.end(), '\0');
  if (!s) return s;
  return write_file(pub, public_key_text(kp.public_key), 0644, overwrite);
}

}  // namespace anim::zmqt
