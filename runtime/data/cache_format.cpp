#include "runtime/data/cache_format.hpp"

#include <charconv>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace anim::data::cache {
namespace {

std::vector<std::string_view> split_tabs(std::string_view line) {
  std::vector<std::string_view> out;
  size_t b = 0;
  while (true) {
    const size_t e = line.find('\t', b);
    out.push_back(line.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b));
    if (e == std::string_view::npos) break;
    b = e + 1;
  }
  return out;
}

template <typename T>
bool to_num(std::string_view s, T& v) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool clean(const std::string& s) {
  return s.find('\t') == std::string::npos && s.find('\n') == std::string::npos;
}

}  // namespace

Status write(const std::string& path, const Header& h, const std::vector<float>& mean,
             const std::vector<float>& std, const float* features) {
  if (static_cast<int64_t>(mean.size()) != h.dim || static_cast<int64_t>(std.size()) != h.dim) {
    return error(Errc::kInvalidArgument, path + ": mean/std size differs from dim");
  }
  std::ostringstream t;
  t << "version\t1\nlayout\t" << h.layout << "\nfps\t" << h.fps << "\ndim\t" << h.dim << "\nrows\t"
    << h.rows << "\njoints\t" << h.skeleton.num_joints() << "\n";
  char buf[128];
  for (int j = 0; j < h.skeleton.num_joints(); ++j) {
    const auto& o = h.skeleton.offsets[static_cast<size_t>(j)];
    std::snprintf(buf, sizeof buf, "\t%d\t%.9g\t%.9g\t%.9g\n",
                  h.skeleton.parents[static_cast<size_t>(j)], o.x(), o.y(), o.z());
    t << "joint\t" << h.skeleton.names[static_cast<size_t>(j)] << buf;
  }
  for (const auto& c : h.clips) {
    for (const std::string* s :
         {&c.name, &c.content, &c.style, &c.split, &c.raw_content, &c.raw_style}) {
      if (!clean(*s) || s->empty()) {
        return error(Errc::kInvalidArgument, path + ": clip field '" + *s + "' empty or has a tab");
      }
    }
    t << "clip\t" << c.name << '\t' << c.content << '\t' << c.style << '\t' << c.dataset << '\t'
      << c.split << '\t' << (c.held_out_combo ? 1 : 0) << '\t' << c.offset << '\t' << c.length
      << '\t' << c.raw_content << '\t' << c.raw_style << '\n';
  }
  std::string text = t.str();
  // data_offset line has a fixed width so its own length does not change the offset.
  const size_t base = 16 + text.size() + std::strlen("data_offset\t") + 20 + 1;
  const uint64_t data_offset = (base + 63) / 64 * 64;
  std::snprintf(buf, sizeof buf, "data_offset\t%020llu\n",
                static_cast<unsigned long long>(data_offset));
  text += buf;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return error(Errc::kIoError, path + ": cannot open for writing");
  out.write(kMagic, 8);
  const uint64_t hl = text.size();
  unsigned char le[8];
  for (int k = 0; k < 8; ++k) le[k] = static_cast<unsigned char>(hl >> (8 * k));
  out.write(reinterpret_cast<const char*>(le), 8);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  const std::string pad(data_offset - 16 - text.size(), '\0');
  out.write(pad.data(), static_cast<std::streamsize>(pad.size()));
  out.write(reinterpret_cast<const char*>(mean.data()),
            static_cast<std::streamsize>(mean.size() * sizeof(float)));
  out.write(reinterpret_cast<const char*>(std.data()),
            static_cast<std::streamsize>(std.size() * sizeof(float)));
  out.write(reinterpret_cast<const char*>(features),
            static_cast<std::streamsize>(h.rows * h.dim * static_cast<int64_t>(sizeof(float))));
  out.close();
  if (!out) return error(Errc::kIoError, path + ": write failed (disk full?)");
  return Status::ok();
}

Result<Header> parse_header(const std::string& path, const unsigned char* data, size_t size) {
  if (size < 16 || std::memcmp(data, kMagic, 8) != 0) {
    return error(Errc::kParseError, path + ": not a dataset cache (bad magic)");
  }
  uint64_t hl = 0;
  for (int k = 0; k < 8; ++k) hl |= static_cast<uint64_t>(data[8 + k]) << (8 * k);
  if (hl > size - 16) return error(Errc::kParseError, path + ": header length beyond file end");
  std::string_view text(reinterpret_cast<const char*>(data + 16), hl);
  Header h;
  int line_no = 0;
  int64_t joints = -1;
  size_t pos = 0;
  auto fail = [&](const std::string& what) {
    return error(Errc::kParseError,
                 path + ": header line " + std::to_string(line_no) + ": " + what);
  };
  while (pos < text.size()) {
    size_t e = text.find('\n', pos);
    if (e == std::string_view::npos) e = text.size();
    std::string_view line = text.substr(pos, e - pos);
    pos = e + 1;
    ++line_no;
    if (line.empty()) continue;
    auto f = split_tabs(line);
    const std::string_view key = f[0];
    if (key == "version") {
      int v = 0;
      if (f.size() != 2 || !to_num(f[1], v) || v != 1) return fail("unsupported version");
    } else if (key == "layout" && f.size() == 2) {
      h.layout = std::string(f[1]);
    } else if (key == "fps" && f.size() == 2) {
      if (!to_num(f[1], h.fps)) return fail("bad fps");
    } else if (key == "dim" && f.size() == 2) {
      if (!to_num(f[1], h.dim) || h.dim <= 0 || h.dim > 100000) return fail("bad dim");
    } else if (key == "rows" && f.size() == 2) {
      if (!to_num(f[1], h.rows) || h.rows < 0) return fail("bad rows");
    } else if (key == "joints" && f.size() == 2) {
      if (!to_num(f[1], joints)) return fail("bad joints");
    } else if (key == "joint" && f.size() == 6) {
      int parent = 0;
      double o[3];
      if (!to_num(f[2], parent) || !to_num(f[3], o[0]) || !to_num(f[4], o[1]) ||
          !to_num(f[5], o[2])) {
        return fail("bad joint line");
      }
      h.skeleton.add_joint(std::string(f[1]), parent, Eigen::Vector3d(o[0], o[1], o[2]));
    } else if (key == "clip" && f.size() == 11) {
      ClipInfo c;
      c.name = std::string(f[1]);
      c.content = std::string(f[2]);
      c.style = std::string(f[3]);
      int held = 0;
      if (!to_num(f[4], c.dataset) || !to_num(f[6], held) || !to_num(f[7], c.offset) ||
          !to_num(f[8], c.length)) {
        return fail("bad clip line");
      }
      c.split = std::string(f[5]);
      c.held_out_combo = held != 0;
      c.raw_content = std::string(f[9]);
      c.raw_style = std::string(f[10]);
      h.clips.push_back(std::move(c));
    } else if (key == "data_offset" && f.size() == 2) {
      if (!to_num(f[1], h.data_offset)) return fail("bad data_offset");
    } else {
      return fail("unknown or malformed entry '" + std::string(key.substr(0, 40)) + "'");
    }
  }
  if (joints != h.skeleton.num_joints()) return fail("joint count mismatch");
  if (Status s = h.skeleton.validate(); !s)
    return error(Errc::kParseError, path + ": " + s.message());
  const uint64_t need = h.data_offset + static_cast<uint64_t>((2 + h.rows) * h.dim) * 4;
  if (h.data_offset < 16 + hl || need > size) {
    return error(Errc::kParseError, path + ": file too short for " + std::to_string(h.rows) +
                                        " rows x " + std::to_string(h.dim) + " (truncated?)");
  }
  for (const auto& c : h.clips) {
    if (c.offset < 0 || c.length < 0 || c.offset + c.length > h.rows) {
      return error(Errc::kParseError, path + ": clip " + c.name + " rows out of range");
    }
  }
  return h;
}

}  // namespace anim::data::cache
