// The label JSON beside each Bandai BVH: good files are listed, broken ones are errors that name
// the file (never an exception or a crash), and labels must agree with the file name.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "runtime/data/bandai.hpp"

namespace fs = std::filesystem;

namespace {

struct Corpus {
  fs::path root;
  fs::path data;
  Corpus() {
    std::random_device rd;
    root = fs::temp_directory_path() / ("anim-bandai-labels-" + std::to_string(rd()));
    data = root / "ds1" / "data";
    fs::create_directories(data);
    fs::create_directories(root / "ds1" / "cfg");
    std::ofstream(root / "ds1" / "cfg" / "content_label.txt") << "0_walk\r\n1_run\n";
    std::ofstream(root / "ds1" / "cfg" / "style_label.txt") << "0_normal\n1_happy\n";
    std::ofstream(data / "dataset-1_walk_normal_001.bvh") << "HIERARCHY\n";
  }
  ~Corpus() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
  void label(const std::string& json) const {
    std::ofstream(data / "dataset-1_walk_normal_001.json") << json;
  }
};

}  // namespace

TEST(BandaiLabels, AGoodLabelIsListed) {
  Corpus c;
  c.label(R"({"content": 0, "style": 0})");
  auto clips = anim::data::list_clips(c.root.string());
  ASSERT_TRUE(clips) << clips.message();
  ASSERT_EQ(clips->size(), 1u);
  EXPECT_EQ((*clips)[0].raw_content, "walk");
  EXPECT_EQ((*clips)[0].raw_style, "normal");
}

TEST(BandaiLabels, BrokenLabelsAreErrorsNamingTheFile) {
  for (const char* bad :
       {"", "{", "not json", R"({"content": "0", "style": 0})", R"({"content": 0})",
        R"({"content": -1, "style": 0})", R"({"content": 99999999999999999999, "style": 0})",
        R"({"content": 5, "style": 0})", R"([0, 0])", "\x01\xff\xfe"}) {
    Corpus c;
    c.label(bad);
    auto clips = anim::data::list_clips(c.root.string());
    ASSERT_FALSE(clips) << "accepted label: " << bad;
    EXPECT_NE(clips.message().find("dataset-1_walk_normal_001.json"), std::string::npos)
        << clips.message();
  }
}

TEST(BandaiLabels, ALabelThatDisagreesWithTheNameIsRefused) {
  Corpus c;
  c.label(R"({"content": 1, "style": 1})");  // run / happy, but the file says walk / normal
  auto clips = anim::data::list_clips(c.root.string());
  ASSERT_FALSE(clips);
  EXPECT_NE(clips.message().find("disagree"), std::string::npos) << clips.message();
}
