#include "runtime/data/bandai.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "runtime/labels/phrases.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/skeleton/fk.hpp"

namespace fs = std::filesystem;

namespace anim::data {
namespace {

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::vector<std::string> read_lines(const fs::path& p) {
  std::vector<std::string> out;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) out.push_back(line);
  }
  return out;
}

// Reads a non-negative integer field of the label JSON ({"content": 0, "style": 3}); anything
// else (not JSON, missing key, wrong type, out of int range) is reported as a bad label.
bool json_int(const nlohmann::json& doc, const std::string& key, int& out) {
  if (!doc.is_object()) return false;
  const auto it = doc.find(key);
  if (it == doc.end() || !it->is_number_integer()) return false;
  const auto v = it->get<int64_t>();
  if (v < 0 || v > std::numeric_limits<int>::max()) return false;
  out = static_cast<int>(v);
  return true;
}

std::string strip_prefix(const std::string& label) {
  const size_t u = label.find('_');
  return u == std::string::npos ? label : label.substr(u + 1);
}

}  // namespace

std::vector<std::string> bandai_archives(const std::string& data_dir) {
  return {data_dir + "/Bandai-Namco-Research-Motiondataset-1.tar.xz",
          data_dir + "/Bandai-Namco-Research-Motiondataset-2.tar.xz"};
}

Status extract_archives(const std::string& data_dir, const std::string& work_dir,
                        std::ostream& progress) {
  std::error_code ec;
  fs::create_directories(work_dir, ec);
  if (ec) return error(Errc::kIoError, work_dir + ": cannot create (" + ec.message() + ")");
  for (const auto& a : bandai_archives(data_dir)) {
    if (!fs::exists(a)) return error(Errc::kNotFound, a + ": archive not found");
    progress << "extracting " << a << "\n" << std::flush;
    const std::string cmd = "tar -xJf " + shell_quote(a) + " -C " + shell_quote(work_dir);
    const int rc = std::system(cmd.c_str());
    if (rc != 0) {
      return error(Errc::kIoError,
                   a + ": extraction failed (`" + cmd + "` exit " + std::to_string(rc) + ")");
    }
  }
  return Status::ok();
}

bool parse_clip_name(const std::string& stem, int& dataset, std::string& content,
                     std::string& style) {
  // dataset-N_{content}_{style}_{id}; contents and styles use '-' internally, never '_'.
  std::vector<std::string> parts;
  std::stringstream ss(stem);
  std::string p;
  while (std::getline(ss, p, '_')) parts.push_back(p);
  if (parts.size() != 4 || parts[0].rfind("dataset-", 0) != 0) return false;
  try {
    dataset = std::stoi(parts[0].substr(8));
  } catch (...) {
    return false;
  }
  content = parts[1];
  style = parts[2];
  return !content.empty() && !style.empty();
}

Result<std::vector<BandaiClip>> list_clips(const std::string& work_dir) {
  std::vector<BandaiClip> out;
  std::error_code ec;
  if (!fs::is_directory(work_dir, ec)) return error(Errc::kNotFound, work_dir + ": no such folder");
  for (const auto& top : fs::directory_iterator(work_dir, ec)) {
    if (!top.is_directory()) continue;
    const fs::path data = top.path() / "data";
    if (!fs::is_directory(data)) continue;
    const auto contents = read_lines(top.path() / "cfg" / "content_label.txt");
    const auto styles = read_lines(top.path() / "cfg" / "style_label.txt");
    for (const auto& e : fs::directory_iterator(data, ec)) {
      if (e.path().extension() != ".bvh") continue;
      BandaiClip c;
      c.path = e.path().string();
      c.name = e.path().stem().string();
      if (!parse_clip_name(c.name, c.dataset, c.raw_content, c.raw_style)) {
        return error(Errc::kParseError, c.path + ": file name is not dataset-N_content_style_id");
      }
      // The JSON beside the BVH is the authoritative label; the name must agree with it.
      const fs::path json = e.path().parent_path() / (c.name + ".json");
      std::ifstream jin(json);
      if (jin) {
        std::stringstream js;
        js << jin.rdbuf();
        const nlohmann::json doc =
            nlohmann::json::parse(js.str(), nullptr, /*allow_exceptions=*/false);
        int ci = -1, si = -1;
        if (!json_int(doc, "content", ci) || !json_int(doc, "style", si) || ci < 0 || si < 0 ||
            static_cast<size_t>(ci) >= contents.size() ||
            static_cast<size_t>(si) >= styles.size()) {
          return error(Errc::kParseError, json.string() + ": bad or out-of-range label indices");
        }
        const std::string jc = strip_prefix(contents[static_cast<size_t>(ci)]);
        const std::string jsn = strip_prefix(styles[static_cast<size_t>(si)]);
        if (jc != c.raw_content || jsn != c.raw_style) {
          return error(Errc::kParseError, json.string() + ": labels (" + jc + ", " + jsn +
                                              ") disagree with the file name");
        }
      }
      if (canonical_content(c.raw_content).empty() || canonical_style(c.raw_style).empty()) {
        return error(Errc::kParseError, c.path + ": label '" + c.raw_content + "'/'" + c.raw_style +
                                            "' not in the phrase vocabulary");
      }
      out.push_back(std::move(c));
    }
  }
  if (ec) return error(Errc::kIoError, work_dir + ": " + ec.message());
  std::sort(out.begin(), out.end(),
            [](const BandaiClip& a, const BandaiClip& b) { return a.name < b.name; });
  return out;
}

Result<BandaiPose> bandai_pose(const skeleton::BvhMotion& m, const std::string& name) {
  const auto& L = skeleton::bandai_layout();
  const int J = m.num_joints();
  if (J != L.num_joints + 1 || m.skeleton.names[0] != "joint_Root") {
    return error(Errc::kInvalidArgument, name + ": not the 22-joint Bandai skeleton");
  }
  for (int j = 0; j < L.num_joints; ++j) {
    if (m.skeleton.names[static_cast<size_t>(j) + 1] != L.skeleton.names[static_cast<size_t>(j)]) {
      return error(Errc::kInvalidArgument, name + ": joint " + std::to_string(j + 1) + " is '" +
                                               m.skeleton.names[static_cast<size_t>(j) + 1] +
                                               "', expected '" +
                                               L.skeleton.names[static_cast<size_t>(j)] + "'");
    }
  }
  BandaiPose p;
  p.frames = m.frames;
  const std::vector<float> wp = skeleton::world_positions(m);
  const int Jo = L.num_joints;
  p.positions.resize(static_cast<size_t>(m.frames * Jo * 3));
  p.rotations.resize(static_cast<size_t>(m.frames * Jo));
  for (int64_t f = 0; f < m.frames; ++f) {
    std::copy(wp.begin() + (f * J + 1) * 3, wp.begin() + (f * J + J) * 3,
              p.positions.begin() + f * Jo * 3);
    for (int j = 0; j < Jo; ++j) {
      // joint_Root's rotation folds into Hips (it is identity in every file, but be exact).
      Eigen::Quaterniond q = m.rotation(f, j + 1);
      if (j == 0) q = m.rotation(f, 0) * q;
      p.rotations[static_cast<size_t>(f * Jo + j)] = q;
    }
  }
  p.skeleton = m.skeleton.without_joints({0});
  return p;
}

Result<std::vector<float>> bandai_clip_features(const std::string& bvh_path, int64_t* frames_out,
                                                skeleton::Skeleton* skeleton_out) {
  auto m = skeleton::read_bvh(bvh_path, 0.01);
  if (!m) return m.status();
  if (std::abs(m->frame_time * 30.0 - 1.0) > 1e-3) {
    return error(Errc::kUnsupported, bvh_path + ": frame time " + std::to_string(m->frame_time) +
                                         " s is not 30 fps (resampling is not implemented)");
  }
  auto pose = bandai_pose(*m, bvh_path);
  if (!pose) return pose.status();
  if (pose->frames < 2) return error(Errc::kInvalidArgument, bvh_path + ": fewer than 2 frames");
  skeleton::EncodeInput in;
  in.positions = pose->positions.data();
  in.local_rotations = pose->rotations.data();
  in.frames = pose->frames;
  auto f = skeleton::encode(skeleton::bandai_layout(), in);
  if (!f) return error(f.status().code(), bvh_path + ": " + f.message());
  if (frames_out) *frames_out = pose->frames - 1;
  if (skeleton_out) *skeleton_out = pose->skeleton;
  return f;
}

}  // namespace anim::data
