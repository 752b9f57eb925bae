// BVH reader. One pass over the text with a cursor that tracks line numbers; hierarchy parsing is
// iterative (an explicit stack) so deeply nested garbage cannot overflow the call stack, and the
// frame count is checked against the bytes left before anything is allocated.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "runtime/core/angles.hpp"
#include "runtime/core/strings.hpp"
#include "runtime/skeleton/bvh.hpp"

namespace anim::skeleton {
namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

class Cursor {
 public:
  Cursor(std::string_view text, const std::string& name) : t_(text), name_(name) {}

  // Skips whitespace, counting lines.
  void skip_space() {
    while (pos_ < t_.size() && is_space(t_[pos_])) {
      if (t_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  // Skips spaces and tabs only (stays on the line).
  void skip_blank() {
    while (pos_ < t_.size() && (t_[pos_] == ' ' || t_[pos_] == '\t' || t_[pos_] == '\r' ||
                                t_[pos_] == '\v' || t_[pos_] == '\f')) {
      ++pos_;
    }
  }
  bool at_end() {
    skip_space();
    return pos_ >= t_.size();
  }
  bool at_line_end() {
    skip_blank();
    return pos_ >= t_.size() || t_[pos_] == '\n';
  }
  std::string_view token() {
    skip_space();
    const size_t b = pos_;
    while (pos_ < t_.size() && !is_space(t_[pos_])) ++pos_;
    return t_.substr(b, pos_ - b);
  }
  // Rest of the current line, trimmed (joint names may contain spaces).
  std::string_view rest_of_line() {
    skip_blank();
    const size_t b = pos_;
    while (pos_ < t_.size() && t_[pos_] != '\n') ++pos_;
    size_t e = pos_;
    while (e > b && is_space(t_[e - 1])) --e;
    return t_.substr(b, e - b);
  }
  // Parses a number at the cursor (after whitespace). Accepts only finite values.
  bool number(double& out, bool same_line = false) {
    if (same_line) {
      skip_blank();
    } else {
      skip_space();
    }
    if (pos_ >= t_.size()) return false;
    const char* b = t_.data() + pos_;
    const char* e = t_.data() + t_.size();
    if (*b == '+') ++b;  // from_chars rejects a leading '+', some exporters write one
    auto r = std::from_chars(b, e, out);
    if (r.ec != std::errc() || (r.ptr < e && !is_space(*r.ptr))) return false;
    if (!std::isfinite(out)) return false;
    pos_ = static_cast<size_t>(r.ptr - t_.data());
    return true;
  }
  bool eof() const { return pos_ >= t_.size(); }
  // The next word (after any whitespace), for messages; does not move the cursor, so the line
  // reported stays the one being parsed.
  std::string peek_word() const {
    size_t b = pos_;
    while (b < t_.size() && is_space(t_[b])) ++b;
    size_t e = b;
    while (e < t_.size() && !is_space(t_[e]) && e - b < 32) ++e;
    std::string w(t_.substr(b, e - b));
    for (char& c : w) {
      if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
    }
    return w.empty() ? std::string("end of file") : "'" + w + "'";
  }
  Status fail(const std::string& what) const {
    return error(Errc::kParseError, name_ + ":" + std::to_string(line_) + ": " + what);
  }
  int line() const { return line_; }
  const std::string& name() const { return name_; }
  size_t remaining() const { return t_.size() - pos_; }

 private:
  std::string_view t_;
  const std::string& name_;
  size_t pos_ = 0;
  int line_ = 1;
};

std::string printable(std::string_view s) {
  std::string w(s.substr(0, 32));
  for (char& c : w) {
    if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  }
  return "'" + w + "'";
}

bool parse_channel(std::string_view s, Channel& c) {
  // Case-insensitive on the axis letter and the word, as exporters vary.
  if (s.size() != 9) return false;
  const std::string lowered = lower(s);
  const char axis = lowered[0];
  const std::string_view kind = std::string_view(lowered).substr(1);
  int a = axis == 'x' ? 0 : axis == 'y' ? 1 : axis == 'z' ? 2 : -1;
  if (a < 0) return false;
  if (kind == "position") {
    c = static_cast<Channel>(static_cast<int>(Channel::kXposition) + a);
    return true;
  }
  if (kind == "rotation") {
    c = static_cast<Channel>(static_cast<int>(Channel::kXrotation) + a);
    return true;
  }
  return false;
}

Status expect(Cursor& c, std::string_view want) {
  std::string found = c.peek_word();
  if (c.token() != want) return c.fail("expected '" + std::string(want) + "', found " + found);
  return Status::ok();
}

Status read_offset(Cursor& c, double scale, Eigen::Vector3d& out) {
  if (Status s = expect(c, "OFFSET"); !s) return s;
  for (int k = 0; k < 3; ++k) {
    double v = 0;
    if (!c.number(v, true)) {
      return c.fail("OFFSET needs 3 finite numbers, found " + c.peek_word());
    }
    out[k] = v * scale;
  }
  if (!c.at_line_end()) return c.fail("OFFSET has more than 3 values: " + c.peek_word());
  return Status::ok();
}

Status read_channels(Cursor& c, std::vector<Channel>& out) {
  if (Status s = expect(c, "CHANNELS"); !s) return s;
  double n = 0;
  if (!c.number(n, true) || n != std::floor(n) || n < 0 || n > 6) {
    return c.fail("CHANNELS count must be 0..6, found " + c.peek_word());
  }
  const int count = static_cast<int>(n);
  out.clear();
  bool seen[6] = {false, false, false, false, false, false};
  for (int k = 0; k < count; ++k) {
    if (c.at_line_end()) {
      return c.fail("CHANNELS " + std::to_string(count) + " lists only " + std::to_string(k) +
                    " channel names");
    }
    std::string_view tok = c.token();
    Channel ch{};
    if (!parse_channel(tok, ch)) return c.fail("unknown channel " + printable(tok));
    if (seen[static_cast<int>(ch)]) return c.fail("duplicate channel " + printable(tok));
    seen[static_cast<int>(ch)] = true;
    out.push_back(ch);
  }
  if (!c.at_line_end()) {
    return c.fail("CHANNELS " + std::to_string(count) +
                  " is followed by extra names: " + c.peek_word());
  }
  return Status::ok();
}

struct PendingJoint {
  int index;  // -1 for an End Site block
};

Status parse_hierarchy(Cursor& c, const BvhReadOptions& opt, BvhMotion& m) {
  if (c.at_end()) return c.fail("empty file (expected HIERARCHY)");
  if (Status s = expect(c, "HIERARCHY"); !s) return s;
  std::vector<PendingJoint> stack;
  bool have_root = false;
  while (true) {
    if (c.at_end()) return c.fail("unexpected end of file inside HIERARCHY");
    const int line = c.line();
    std::string word = c.peek_word();
    std::string_view tok = c.token();
    if (tok == "ROOT" || tok == "JOINT") {
      if (tok == "ROOT") {
        if (have_root) return c.fail("more than one ROOT is not supported");
        if (!stack.empty()) return c.fail("ROOT inside another joint");
      } else if (stack.empty() || stack.back().index < 0) {
        return c.fail(stack.empty() ? "JOINT outside ROOT" : "JOINT inside an End Site");
      }
      std::string name(c.rest_of_line());
      if (name.empty()) return c.fail(std::string(tok) + " without a name");
      if (m.skeleton.num_joints() >= opt.max_joints) {
        return c.fail("more than " + std::to_string(opt.max_joints) + " joints");
      }
      if (m.skeleton.index_of(name) >= 0) return c.fail("duplicate joint name '" + name + "'");
      if (Status s = expect(c, "{"); !s) return s;
      Eigen::Vector3d off;
      if (Status s = read_offset(c, opt.scale, off); !s) return s;
      std::vector<Channel> ch;
      if (Status s = read_channels(c, ch); !s) return s;
      const int parent = stack.empty() ? -1 : stack.back().index;
      const int idx = m.skeleton.add_joint(std::move(name), parent, off);
      m.channels.push_back(std::move(ch));
      stack.push_back({idx});
      have_root = true;
    } else if (tok == "End") {
      if (stack.empty() || stack.back().index < 0) return c.fail("End Site outside a joint");
      std::string_view site = c.token();
      if (site != "Site") return c.fail("expected 'Site' after 'End', found " + printable(site));
      if (Status s = expect(c, "{"); !s) return s;
      Eigen::Vector3d off;
      if (Status s = read_offset(c, opt.scale, off); !s) return s;
      const auto j = static_cast<size_t>(stack.back().index);
      if (!m.skeleton.has_end_site[j]) {
        m.skeleton.has_end_site[j] = true;
        m.skeleton.end_sites[j] = off;
      }
      stack.push_back({-1});
    } else if (tok == "}") {
      if (stack.empty()) return c.fail("unbalanced '}'");
      stack.pop_back();
      if (stack.empty()) {
        // The root is closed; more ROOTs would follow here, MOTION otherwise.
        if (c.at_end()) return c.fail("missing MOTION section");
        std::string next = c.peek_word();
        if (next == "'MOTION'") return Status::ok();
        if (next == "'ROOT'") continue;  // reported as "more than one ROOT" above
        return c.fail("expected MOTION after the hierarchy, found " + next);
      }
    } else if (tok == "MOTION") {
      return c.fail("MOTION before the hierarchy was closed (" + std::to_string(stack.size()) +
                    " open blocks)");
    } else {
      (void)line;
      return c.fail("unexpected " + word + " in HIERARCHY");
    }
  }
}

// The MOTION header: "Frames: N" and "Frame Time: dt", checked against the limits; `frames_line`
// is where N stood (for the size errors).
Status parse_motion_header(Cursor& c, const BvhReadOptions& opt, int64_t& frames, int& frames_line,
                           double& dt) {
  if (Status s = expect(c, "MOTION"); !s) return s;
  // "Frames:" N
  std::string_view tok = c.token();
  if (tok == "Frames") {
    if (c.token() != ":") return c.fail("expected 'Frames:'");
  } else if (tok != "Frames:") {
    return c.fail("expected 'Frames:', found " + printable(tok));
  }
  double nf = 0;
  if (!c.number(nf, true) || nf < 0 || nf != std::floor(nf)) {
    return c.fail("Frames: needs a non-negative integer, found " + c.peek_word());
  }
  if (nf > static_cast<double>(opt.max_frames)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", nf);
    return c.fail(std::string("Frames: ") + buf + " exceeds the limit of " +
                  std::to_string(opt.max_frames));
  }
  frames = static_cast<int64_t>(nf);
  frames_line = c.line();
  // "Frame Time:" dt
  if (c.token() != "Frame") return c.fail("expected 'Frame Time:'");
  tok = c.token();
  if (tok == "Time") {
    if (c.token() != ":") return c.fail("expected 'Frame Time:'");
  } else if (tok != "Time:") {
    return c.fail("expected 'Frame Time:', found " + printable(tok));
  }
  dt = 0;
  if (!c.number(dt, true)) {
    return c.fail("Frame Time: needs a positive number of seconds, found " + c.peek_word());
  }
  if (!(dt > 0) || dt > 3600) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", dt);
    return c.fail(std::string("Frame Time: must be in (0, 3600] seconds, found ") + buf);
  }
  return Status::ok();
}

// Rejects frame counts the file cannot possibly hold (each of the C values per frame takes at
// least 2 bytes, "0 ") or that exceed max_poses, before allocating for them.
Status check_motion_size(Cursor& c, const BvhReadOptions& opt, int64_t frames, int frames_line,
                         int J, int C) {
  if (frames > 0 && C > 0 &&
      static_cast<double>(frames) * C > static_cast<double>(c.remaining()) / 2.0 + 1.0) {
    return error(Errc::kParseError,
                 c.name() + ":" + std::to_string(frames_line) +
                     ": truncated MOTION block: " + "Frames: " + std::to_string(frames) + " x " +
                     std::to_string(C) + " channels cannot fit in the remaining " +
                     std::to_string(c.remaining()) + " bytes");
  }
  if (J > 0 && static_cast<double>(frames) * J > static_cast<double>(opt.max_poses)) {
    return error(Errc::kParseError, c.name() + ":" + std::to_string(frames_line) +
                                        ": Frames: " + std::to_string(frames) + " x " +
                                        std::to_string(J) + " joints exceeds the " + "limit of " +
                                        std::to_string(opt.max_poses) + " stored poses");
  }
  return Status::ok();
}

// Frame f's C channel values, which must fill exactly one line.
Status read_frame_values(Cursor& c, int64_t f, int64_t frames, int C, std::vector<double>& vals) {
  c.skip_space();
  const int line = c.line();
  for (int k = 0; k < C; ++k) {
    if (c.at_line_end()) {
      if (c.eof()) {
        return c.fail("truncated MOTION block: frame " + std::to_string(f + 1) + " of " +
                      std::to_string(frames) + " has " + std::to_string(k) + " of " +
                      std::to_string(C) + " values");
      }
      return c.fail("frame " + std::to_string(f + 1) + " has " + std::to_string(k) +
                    " values, expected " + std::to_string(C));
    }
    if (!c.number(vals[static_cast<size_t>(k)], true)) {
      return c.fail("frame " + std::to_string(f + 1) + " value " + std::to_string(k + 1) +
                    ": not a finite number: " + c.peek_word());
    }
  }
  if (!c.at_line_end()) {
    return c.fail("frame " + std::to_string(f + 1) + " has more than " + std::to_string(C) +
                  " values (line " + std::to_string(line) + ")");
  }
  return Status::ok();
}

// Frame f's pose from its channel values: translations (scaled; the OFFSET where a joint has no
// position channel) and rotations composed in channel order.
void set_frame_pose(BvhMotion& m, int64_t f, const std::vector<double>& vals, double scale) {
  static const Eigen::Vector3d kAxes[3] = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                           Eigen::Vector3d::UnitZ()};
  const int J = m.skeleton.num_joints();
  size_t v = 0;
  for (int j = 0; j < J; ++j) {
    const auto idx = static_cast<size_t>(f * J + j);
    Eigen::Vector3d t = m.skeleton.offsets[static_cast<size_t>(j)];
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    for (Channel ch : m.channels[static_cast<size_t>(j)]) {
      const double x = vals[v++];
      const int ci = static_cast<int>(ch);
      if (ci < 3) {
        t[ci] = x * scale;
      } else {
        q = q * Eigen::Quaterniond(Eigen::AngleAxisd(x * kDegToRad, kAxes[ci - 3]));
      }
    }
    m.rotations[idx] = q.normalized();
    m.translations[idx] = t;
  }
}

Status parse_motion(Cursor& c, const BvhReadOptions& opt, BvhMotion& m) {
  int64_t frames = 0;
  int frames_line = 0;
  double dt = 0;
  if (Status s = parse_motion_header(c, opt, frames, frames_line, dt); !s) return s;
  m.frame_time = dt;

  const int J = m.skeleton.num_joints();
  int C = 0;
  for (const auto& ch : m.channels) C += static_cast<int>(ch.size());
  if (Status s = check_motion_size(c, opt, frames, frames_line, J, C); !s) return s;
  m.frames = frames;
  m.rotations.assign(static_cast<size_t>(frames * J), Eigen::Quaterniond::Identity());
  m.translations.resize(static_cast<size_t>(frames * J));

  std::vector<double> vals(static_cast<size_t>(C));
  for (int64_t f = 0; f < frames; ++f) {
    if (Status s = read_frame_values(c, f, frames, C, vals); !s) return s;
    set_frame_pose(m, f, vals, opt.scale);
  }
  if (!c.at_end()) {
    return c.fail("unexpected data after the last of " + std::to_string(frames) +
                  " frames: " + c.peek_word());
  }
  return Status::ok();
}

}  // namespace

Result<BvhMotion> parse_bvh(std::string_view text, const std::string& name_for_errors,
                            const BvhReadOptions& options) {
  if (!(options.scale > 0) || !std::isfinite(options.scale)) {
    return error(Errc::kInvalidArgument, name_for_errors + ": scale must be positive");
  }
  BvhMotion m;
  Cursor c(text, name_for_errors);
  if (text.find('\0') != std::string_view::npos) {
    // Binary data: find the line for the message.
    const size_t z = text.find('\0');
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(z), '\n');
    return error(Errc::kParseError, name_for_errors + ":" + std::to_string(line) +
                                        ": NUL byte (binary data, not a BVH text file)");
  }
  if (Status s = parse_hierarchy(c, options, m); !s) return s;
  if (Status s = parse_motion(c, options, m); !s) return s;
  if (Status s = m.skeleton.validate(); !s) {
    return error(Errc::kParseError, name_for_errors + ": " + s.message());
  }
  return m;
}

Result<BvhMotion> parse_bvh(std::string_view text, const std::string& name_for_errors,
                            double scale) {
  BvhReadOptions o;
  o.scale = scale;
  return parse_bvh(text, name_for_errors, o);
}

Result<BvhMotion> read_bvh(const std::string& path, const BvhReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return error(Errc::kNotFound, path + ": cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return error(Errc::kIoError, path + ": cannot determine size");
  in.seekg(0, std::ios::beg);
  std::string text(static_cast<size_t>(size), '\0');
  if (size > 0 && !in.read(text.data(), size)) return error(Errc::kIoError, path + ": read failed");
  return parse_bvh(text, path, options);
}

Result<BvhMotion> read_bvh(const std::string& path, double scale) {
  BvhReadOptions o;
  o.scale = scale;
  return read_bvh(path, o);
}

}  // namespace anim::skeleton
