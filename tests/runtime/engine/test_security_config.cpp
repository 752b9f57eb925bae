// [zmq] security keys in the daemon config: parsed, checked together, and named by a reload.
#include <gtest/gtest.h>

#include <string>

#include "runtime/engine/config.hpp"
#include "runtime/engine/reload_diff.hpp"

namespace anim::engine {
namespace {

TEST(EngineSecurityConfig, KeysAreRead) {
  auto p = parse_config(
      "[zmq]\ncurve_secret_key_file = \"/etc/motiond/server.key\"\n"
      "curve_clients_file = \"/etc/motiond/clients.allow\"\nallow_insecure_remote = true\n",
      "t.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_EQ(p->security.secret_key_file, "/etc/motiond/server.key");
  EXPECT_EQ(p->security.clients_file, "/etc/motiond/clients.allow");
  EXPECT_TRUE(p->security.allow_insecure_remote);
  auto d = parse_config("", "t.toml");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->security.curve());
  EXPECT_FALSE(d->security.allow_insecure_remote);
}

TEST(EngineSecurityConfig, KeyWithoutAllowlistAndWrongTypesAreErrors) {
  auto half = parse_config("[zmq]\ncurve_secret_key_file = \"s.key\"\n", "t.toml");
  ASSERT_FALSE(half);
  EXPECT_EQ(half.message().rfind("t.toml", 0), 0u) << half.message();
  EXPECT_NE(half.message().find("curve_clients_file"), std::string::npos) << half.message();
  auto other_half = parse_config("[zmq]\ncurve_clients_file = \"c.allow\"\n", "t.toml");
  ASSERT_FALSE(other_half);
  EXPECT_NE(other_half.message().find("curve_secret_key_file"), std::string::npos);
  auto type = parse_config("[zmq]\nallow_insecure_remote = \"yes\"\n", "t.toml");
  ASSERT_FALSE(type);
  EXPECT_NE(type.message().find("t.toml:2: [zmq] allow_insecure_remote must be a boolean"),
            std::string::npos)
      << type.message();
}

TEST(EngineSecurityConfig, ReloadNamesTheKeys) {
  for (const char* toml :
       {"[zmq]\nallow_insecure_remote = true\n",
        "[zmq]\ncurve_secret_key_file = \"s.key\"\ncurve_clients_file = \"c.allow\"\n"}) {
    auto p = parse_config(toml, "t.toml");
    ASSERT_TRUE(p) << p.message();
    const auto keys = keys_needing_restart(default_params(), *p);
    ASSERT_EQ(keys.size(), 1u) << toml;
    EXPECT_EQ(keys[0], "[zmq] curve_secret_key_file/curve_clients_file/allow_insecure_remote");
  }
}

}  // namespace
}  // namespace anim::engine
