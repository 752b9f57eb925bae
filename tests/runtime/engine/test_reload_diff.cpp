// SIGHUP reload: every key that is bound at start must be named when it changed.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "runtime/engine/config.hpp"
#include "runtime/engine/reload_diff.hpp"

namespace anim::engine {
namespace {

std::vector<std::string> restart_keys_for(const std::string& changed_toml) {
  auto loaded = parse_config(changed_toml, "test.toml");
  EXPECT_TRUE(loaded.ok()) << loaded.message();
  if (!loaded.ok()) return {"<parse error>"};
  return keys_needing_restart(default_params(), *loaded);
}

TEST(ReloadDiff, LiveKeysNeedNoRestart) {
  EXPECT_TRUE(restart_keys_for("").empty());
  EXPECT_TRUE(restart_keys_for("[stream]\nidle_text = \"walk\"\nhorizon_frames = 45\n").empty());
}

TEST(ReloadDiff, EachStartBoundKeyIsNamed) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[model]\nguidance = 2.5\n", "[model] guidance"},
      {"[model]\neta = 0.5\n", "[model] eta"},
      {"[model]\nattention_window = 20\n", "[model] attention_window"},
      {"[model]\nattention_full_zone = 10\n", "[model] attention_full_zone"},
      {"[model]\njump_guard_speed = 9.0\n", "[model] jump_guard_speed"},
      {"[model]\nattention_window_min_t = 300\n", "[model] attention_window_min_t"},
      {"[model]\nbpe_denoising_step = 250\n", "[model] bpe_denoising_step"},
      {"[model]\ntorch_threads = 2\n", "[model] torch_threads"},
      {"[model]\nbundle = \"models/other\"\n", "[model] bundle"},
      {"[publish]\nrate_hz = 100.0\n", "[publish] rate_hz"},
      {"[publish]\nsoft_frames = 2.0\n", "[publish] soft_frames"},
      {"[publish]\nrealtime = false\n", "[publish] realtime"},
      {"[publish]\nrt_priority = 20\n", "[publish] rt_priority"},
      {"[host]\nblas_threads = 2\n", "[host] blas_threads"},
      {"[host]\ncpu_latency_us = -1\n", "[host] cpu_latency_us"},
      {"[host]\nlock_memory = false\n", "[host] lock_memory"},
      {"[zmq]\ncommand = \"tcp://127.0.0.1:6000\"\n", "[zmq] command"},
      {"[zmq]\nstream = \"tcp://127.0.0.1:6001\"\n", "[zmq] stream"},
      {"[zmq]\nsndhwm = 100\n", "[zmq] sndhwm"},
      {"[zmq]\nmax_message_bytes = 4096\n", "[zmq] max_message_bytes"},
      {"[zmq]\ntopic_pose = \"p\"\n", "[zmq] topic_*"},
      {"[can]\nrecord_max_mb = 10\n", "[can] record_max_mb"},
      {"[can]\nfeedback_timeout_ms = 500\n", "[can] feedback_timeout_ms"},
      {"[vmc]\nport = 40000\n", "[vmc] port"},
      {"[vmc]\nhost = \"10.0.0.2\"\n", "[vmc] host"},
      {"[viewer]\nenabled = true\n", "[viewer] enabled"},
      {"[viewer]\nport = 9000\n", "[viewer] host/port/allow_remote/max_clients/client_queue"},
  };
  for (const auto& [toml, key] : cases) {
    const auto keys = restart_keys_for(toml);
    ASSERT_EQ(keys.size(), 1u) << toml;
    EXPECT_EQ(keys[0], key) << toml;
  }
}

TEST(ReloadDiff, SeveralChangesAreAllNamed) {
  const auto keys = restart_keys_for(
      "[model]\nguidance = 2.0\n[publish]\nrate_hz = 100.0\n[stream]\nidle_text = \"walk\"\n");
  EXPECT_EQ(keys, (std::vector<std::string>{"[model] guidance", "[publish] rate_hz"}));
}

}  // namespace
}  // namespace anim::engine
