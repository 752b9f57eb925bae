// [sampling] decode / decode_velocity_weight (runtime/generate/decode_key.hpp): default ric,
// every name parses, bad values are errors that name the key, and writing reads back.
#include <gtest/gtest.h>

#include <sstream>
#include <string_view>

#include "runtime/generate/decode_key.hpp"

namespace anim::generate {
namespace {

Result<skeleton::DecodeOptions> parse(const std::string& text) {
  return decode_options_from_toml(toml::parse(text, std::string_view{"bundle.toml"}),
                                  "bundle.toml");
}

TEST(DecodeKey, AbsentIsRic) {
  for (const char* text : {"", "[sampling]\nsteps = 20\n"}) {
    auto o = parse(text);
    ASSERT_TRUE(o.ok()) << o.message();
    EXPECT_EQ(o->method, skeleton::Decode::kRic);
    EXPECT_EQ(o->velocity_weight, skeleton::kDefaultFusedVelocityWeight);
  }
}

TEST(DecodeKey, Names) {
  auto ric = parse("[sampling]\ndecode = \"ric\"\n");
  auto fk = parse("[sampling]\ndecode = \"fk\"\n");
  auto fused = parse("[sampling]\ndecode = \"fused\"\ndecode_velocity_weight = 8\n");
  ASSERT_TRUE(ric.ok() && fk.ok() && fused.ok());
  EXPECT_EQ(ric->method, skeleton::Decode::kRic);
  EXPECT_EQ(fk->method, skeleton::Decode::kFk);
  EXPECT_EQ(fused->method, skeleton::Decode::kFused);
  EXPECT_EQ(fused->velocity_weight, 8.0);
}

TEST(DecodeKey, BadValuesAreErrors) {
  for (const char* text :
       {"[sampling]\ndecode = \"smooth\"\n", "[sampling]\ndecode = \"\"\n",
        "[sampling]\ndecode = 1\n", "[sampling]\ndecode_velocity_weight = -1.0\n",
        "[sampling]\ndecode_velocity_weight = 1e9\n",
        "[sampling]\ndecode_velocity_weight = \"4\"\n",
        "[sampling]\ndecode_velocity_weight = nan\n"}) {
    auto o = parse(text);
    ASSERT_FALSE(o.ok()) << text;
    EXPECT_EQ(o.status().code(), Errc::kParseError) << text;
    EXPECT_NE(o.message().find("bundle.toml: [sampling] decode"), std::string::npos) << o.message();
  }
  auto o = parse("[sampling]\ndecode = \"smooth\"\n");
  EXPECT_NE(o.message().find("ric, fk, fused"), std::string::npos) << o.message();
}

TEST(DecodeKey, WriteReadsBack) {
  for (auto m : {skeleton::Decode::kRic, skeleton::Decode::kFk, skeleton::Decode::kFused}) {
    toml::table root{{"sampling", toml::table{{"steps", 20}}}};
    decode_options_to_toml({m, 2.5}, *root["sampling"].as_table());
    std::ostringstream s;
    s << root;
    auto o = parse(s.str());
    ASSERT_TRUE(o.ok()) << o.message();
    EXPECT_EQ(o->method, m);
    if (m == skeleton::Decode::kFused) {
      EXPECT_EQ(o->velocity_weight, 2.5);
    }
    // The default writes nothing: such bundles read as before everywhere.
    if (m == skeleton::Decode::kRic) {
      EXPECT_EQ(s.str().find("decode"), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace anim::generate
