// The viewer page's HTTP side without sockets: which targets map to page files (and that no
// target escapes the web root), the browser checks on POST /api/command, and the JSON <->
// msgpack bridge (bad bodies get the protocol's error codes; good ones reach the command
// codec as the same request a ZeroMQ client would send).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "transports/foxglove/http_api.hpp"
#include "transports/foxglove/schemas.hpp"
#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/value.hpp"

namespace fx = anim::foxglove;
namespace mpk = anim::mpk;
using json = nlohmann::json;

TEST(ViewerHttp, PageTargetsMapToFilesInsideTheRoot) {
  auto a = fx::resolve_asset("/");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->path, "index.html");
  EXPECT_EQ(a->content_type, "text/html; charset=utf-8");
  EXPECT_EQ(fx::resolve_asset("/index.html?x=1")->path, "index.html");
  a = fx::resolve_asset("/assets/viewer.js?v=3");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->path, "assets/viewer.js");
  EXPECT_EQ(a->content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(fx::resolve_asset("/assets/viewer.css")->content_type, "text/css; charset=utf-8");
  for (const char* bad :
       {"", "/x", "/assets/", "/assets/../index.html", "/assets/..", "/assets/.hidden",
        "/assets/a/b.js", "/assets/%2e%2e", "/assets/a\\b", "//etc/passwd", "/../etc/passwd",
        "/assets/a b.js", "/api/command", "/index.html/"}) {
    EXPECT_FALSE(fx::resolve_asset(bad)) << bad;
  }
  EXPECT_FALSE(fx::resolve_asset("/assets/" + std::string(129, 'a')));
  EXPECT_TRUE(fx::resolve_asset("/assets/" + std::string(128, 'a')));
}

TEST(ViewerHttp, CommandHeadersRefuseOtherSitesAndHostNames) {
  EXPECT_EQ(fx::check_command_headers("127.0.0.1:8765", ""), "");
  EXPECT_EQ(fx::check_command_headers("127.0.0.1:8765", "http://127.0.0.1:8765"), "");
  EXPECT_EQ(fx::check_command_headers("localhost:8765", "http://localhost:8765"), "");
  EXPECT_EQ(fx::check_command_headers("[::1]:8765", "http://[::1]:8765"), "");
  EXPECT_EQ(fx::check_command_headers("10.0.0.5:8765", ""), "");  // allow_remote binds
  // Another site's page (cross-origin) and DNS rebinding (a host name resolving here).
  EXPECT_NE(fx::check_command_headers("127.0.0.1:8765", "http://evil.example"), "");
  EXPECT_NE(fx::check_command_headers("127.0.0.1:8765", "null"), "");
  EXPECT_NE(fx::check_command_headers("evil.example:8765", "http://evil.example:8765"), "");
  EXPECT_NE(fx::check_command_headers("", ""), "");
  EXPECT_NE(fx::check_command_headers("[::1", ""), "");
  EXPECT_NE(fx::check_command_headers("[::1]x", ""), "");
  EXPECT_NE(fx::check_command_headers(std::string(300, '1'), ""), "");
}

TEST(ViewerHttp, JsonCommandBecomesTheSameMsgpackRequest) {
  const auto c = fx::json_command_to_msgpack(
      R"({"v":1,"op":"say","text":"wave right hand","seconds":3,"mode":"queue","id":[1,"a"]})",
      16384);
  ASSERT_TRUE(c.ok()) << c.message;
  auto pr = mpk::parse_request(c.msgpack, {});
  ASSERT_FALSE(pr.error) << pr.error->message;
  EXPECT_EQ(pr.request->op, mpk::Op::kSay);
  EXPECT_EQ(pr.request->text, "wave right hand");
  ASSERT_TRUE(pr.request->seconds);
  EXPECT_DOUBLE_EQ(*pr.request->seconds, 3.0);
  // Fractional seconds and nulls survive the bridge too.
  const auto d = fx::json_command_to_msgpack(
      R"({"v":1,"op":"queue","text":"bow","seconds":1.5,"x":null})", 16384);
  ASSERT_TRUE(d.ok());
  pr = mpk::parse_request(d.msgpack, {});
  ASSERT_FALSE(pr.error);
  EXPECT_DOUBLE_EQ(*pr.request->seconds, 1.5);
  EXPECT_EQ(pr.request->ignored_keys, (std::vector<std::string>{"x"}));
}

TEST(ViewerHttp, BadBodiesGetClearErrors) {
  auto c = fx::json_command_to_msgpack("{\"v\":1,", 16384);
  EXPECT_EQ(c.code, "malformed");
  EXPECT_EQ(c.message, "malformed JSON");
  c = fx::json_command_to_msgpack("[1,2]", 16384);
  EXPECT_EQ(c.code, "malformed");
  EXPECT_NE(c.message.find("JSON object"), std::string::npos);
  c = fx::json_command_to_msgpack("", 16384);
  EXPECT_EQ(c.code, "malformed");
  c = fx::json_command_to_msgpack(std::string(100, '['), 16384);
  EXPECT_EQ(c.code, "malformed");
  EXPECT_NE(c.message.find("deeper than 8"), std::string::npos);
  c = fx::json_command_to_msgpack("{\"text\":\"" + std::string(20000, 'a') + "\"}", 16384);
  EXPECT_EQ(c.code, "too_long");
  c = fx::json_command_to_msgpack("{\"text\":\"\xff\xfe\"}", 16384);  // not UTF-8
  EXPECT_EQ(c.code, "malformed");
  // What the command codec says about a well-formed but wrong request stays its business.
  c = fx::json_command_to_msgpack(R"({"v":2,"op":"say"})", 16384);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(mpk::parse_request(c.msgpack, {}).error->code, "bad_version");
}

TEST(ViewerHttp, ReplyBecomesJsonWithTheSameKeys) {
  mpk::Map err{{"code", "unknown_action"},
               {"message", "no action"},
               {"known_actions", mpk::Array{"walk", "bow"}}};
  mpk::Map m{
      {"v", 1}, {"ok", false}, {"op", "say"}, {"error", std::move(err)}, {"starts_in_s", 0.25}};
  const json j = json::parse(fx::msgpack_reply_to_json(mpk::encode(mpk::Value(std::move(m)))));
  EXPECT_EQ(j["v"], 1);
  EXPECT_EQ(j["ok"], false);
  EXPECT_EQ(j["error"]["code"], "unknown_action");
  EXPECT_EQ(j["error"]["known_actions"], json::array({"walk", "bow"}));
  EXPECT_DOUBLE_EQ(j["starts_in_s"].get<double>(), 0.25);
  const json bad = json::parse(fx::msgpack_reply_to_json("\xc1"));
  EXPECT_EQ(bad["error"]["code"], "internal");
  const json e = json::parse(fx::error_reply_json("too_long", "big \xff"));
  EXPECT_EQ(e["ok"], false);
  EXPECT_EQ(e["error"]["code"], "too_long");
}

// Our SceneUpdate schema: valid JSON Schema text of an object with the fields we send.
TEST(ViewerHttp, SceneUpdateSchemaDeclaresWhatTheSkeletonSends) {
  const json s = json::parse(fx::scene_update_schema());
  EXPECT_EQ(s["title"], "foxglove.SceneUpdate");
  EXPECT_EQ(s["type"], "object");
  const json& ent = s["properties"]["entities"]["items"]["properties"];
  for (const char* k : {"timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata",
                        "spheres", "lines", "texts"})
    EXPECT_TRUE(ent.contains(k)) << k;
  EXPECT_EQ(ent["lines"]["items"]["properties"]["points"]["items"]["properties"]["z"]["type"],
            "number");
}
