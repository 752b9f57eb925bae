#include <gtest/gtest.h>

#include "runtime/train/train_config.hpp"

namespace anim::train {
namespace {

TEST(TrainConfig, DefaultFileParses) {
  auto c = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/default.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->model.latent_dim, 256);
  EXPECT_EQ(c->text.out_dim, c->model.clip_dim);
  EXPECT_FALSE(c->model_input_feats_set);
  EXPECT_FALSE(c->optim.double_step);
  auto again = parse_train_config(to_toml_string(*c), "roundtrip");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->optim.lr, c->optim.lr);
  EXPECT_EQ(again->model.num_layers, c->model.num_layers);
  EXPECT_EQ(again->sampling.steps, c->sampling.steps);
  EXPECT_EQ(again->sampling.eta, c->sampling.eta);
  EXPECT_EQ(c->sampling.eta, 1.0);  // the default model samples ancestrally (MODEL_CARD.md)
}

TEST(TrainConfig, ErrorsNameKeyAndLine) {
  auto r = parse_train_config("[train]\nsteps = 10\nbatch = 3\n", "x.toml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("x.toml: key 'train.batch' (line 3): unknown key"), std::string::npos)
      << r.message();
  auto r2 = parse_train_config("[train]\nlr = \"fast\"\n", "x.toml");
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.message().find("train.lr"), std::string::npos);
  auto r3 = parse_train_config("[train]\nmin_crop = 100\nmax_crop = 50\n", "x.toml");
  EXPECT_FALSE(r3.ok());
  auto r4 = parse_train_config("[model]\nlatent_dim = -4\n", "x.toml");
  EXPECT_FALSE(r4.ok());
  auto r5 = parse_train_config("[oops]\n", "x.toml");
  EXPECT_FALSE(r5.ok());
  auto r6 = parse_train_config("[train\n", "x.toml");
  ASSERT_FALSE(r6.ok());
  EXPECT_NE(r6.message().find("x.toml:1"), std::string::npos) << r6.message();
  auto r7 = parse_train_config("[sampling]\neta = 1.5\n", "x.toml");
  ASSERT_FALSE(r7.ok());
  EXPECT_NE(r7.message().find("sampling.eta"), std::string::npos) << r7.message();
  auto r8 = parse_train_config("[model]\nrpe_horizon = 50\n[sampling]\nattention_window = 60\n",
                               "x.toml");
  ASSERT_FALSE(r8.ok());
  EXPECT_NE(r8.message().find("attention_window"), std::string::npos) << r8.message();
  EXPECT_FALSE(load_train_config("/nonexistent.toml").ok());
}

// The fine-tune that made the default model carries its sampler defaults into the bundle.
TEST(TrainConfig, FinetuneConfigKeepsTheShippedSamplerWindow) {
  auto c = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/finetune-balanced.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->sampling.attention_window, 15);
  EXPECT_EQ(c->sampling.attention_full_zone, 18);
  auto again = parse_train_config(to_toml_string(*c), "roundtrip");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->sampling.attention_window, 15);
  EXPECT_EQ(again->sampling.attention_window_min_t, 0);
  EXPECT_EQ(again->sampling.attention_full_zone, 18);
}

// Speed augmentation keys: parsed, checked, and written back only when on (older configs keep
// their exact text, which checkpoints store).
TEST(TrainConfig, SpeedAugmentationKeys) {
  auto c = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/finetune-speed.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->optim.speed_prob, 0.5);
  EXPECT_EQ(c->optim.speed_max, 2.5);
  ASSERT_FALSE(c->optim.speed_contents.empty());
  EXPECT_EQ(c->optim.speed_contents.front(), "bow");
  auto again = parse_train_config(to_toml_string(*c), "roundtrip");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->optim.speed_contents, c->optim.speed_contents);
  EXPECT_EQ(again->optim.speed_max, 2.5);
  auto plain = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/default.toml");
  ASSERT_TRUE(plain.ok());
  // Without augmentation none of its keys is written (older runs' stored text stays the same).
  for (const char* key : {"speed_prob", "speed_max", "speed_contents"})
    EXPECT_EQ(to_toml_string(*plain).find(key), std::string::npos) << key;

  auto no_max = parse_train_config("[train]\nspeed_prob = 0.5\n", "x.toml");
  ASSERT_FALSE(no_max.ok());
  EXPECT_NE(no_max.message().find("speed_max"), std::string::npos) << no_max.message();
  auto not_list = parse_train_config("[train]\nspeed_contents = \"bow\"\n", "x.toml");
  ASSERT_FALSE(not_list.ok());
  EXPECT_NE(not_list.message().find("train.speed_contents"), std::string::npos);
  EXPECT_FALSE(parse_train_config("[train]\nspeed_max = 9.0\n", "x.toml").ok());
}

// The config that trained the session-13 default, and the guard keys it hands to the bundle.
TEST(TrainConfig, LowLrSpeedFineTuneAndGuardKeys) {
  auto c =
      load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/finetune-speed-lowlr.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_DOUBLE_EQ(c->optim.lr, 3e-5);
  EXPECT_EQ(c->optim.speed_prob, 0.5);
  EXPECT_EQ(c->sampling.jump_guard_speed, 12.0);
  EXPECT_EQ(c->sampling.jump_guard_deviation, 0.2);
  auto again = parse_train_config(to_toml_string(*c), "roundtrip");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->sampling.jump_guard_deviation, 0.2);
  EXPECT_FALSE(parse_train_config("[sampling]\njump_guard_deviation = -1.0\n", "x.toml").ok());
  auto absent = parse_train_config("[sampling]\njump_guard_speed = 12.0\n", "x.toml");
  ASSERT_TRUE(absent.ok()) << absent.message();
  EXPECT_EQ(absent->sampling.jump_guard_deviation, 0.0);
  EXPECT_EQ(to_toml_string(*absent).find("jump_guard_deviation"), std::string::npos);
}

// The bundle's decode keys in [sampling] reach the bundle the run exports; absent = ric.
TEST(TrainConfig, DecodeKeys) {
  auto c = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/v2.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->sampling.decode.method, skeleton::Decode::kFused);
  EXPECT_EQ(c->sampling.decode.velocity_weight, 4.0);
  auto again = parse_train_config(to_toml_string(*c), "roundtrip");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->sampling.decode.method, skeleton::Decode::kFused);
  auto absent = parse_train_config("[sampling]\nsteps = 20\n", "x.toml");
  ASSERT_TRUE(absent.ok()) << absent.message();
  EXPECT_EQ(absent->sampling.decode.method, skeleton::Decode::kRic);
  EXPECT_EQ(to_toml_string(*absent).find("decode"), std::string::npos);
  auto bad = parse_train_config("[sampling]\ndecode = \"smooth\"\n", "x.toml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("decode"), std::string::npos) << bad.message();
}

// The long run's two-segment crops: parsed, written back, absent when off, range-checked.
TEST(TrainConfig, CompositionKeys) {
  auto c = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/v2.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->optim.composition_prob, 0.5);
  EXPECT_EQ(c->optim.composition_blend, 16);
  auto again = parse_train_config(to_toml_string(*c), "roundtrip");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->optim.composition_prob, 0.5);
  EXPECT_EQ(again->optim.composition_blend, 16);
  auto off = parse_train_config("[train]\nsteps = 10\n", "x.toml");
  ASSERT_TRUE(off.ok()) << off.message();
  EXPECT_EQ(off->optim.composition_prob, 0.0);
  EXPECT_EQ(to_toml_string(*off).find("composition"), std::string::npos);
  auto bad = parse_train_config("[train]\ncomposition_prob = 1.5\n", "x.toml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("composition_prob"), std::string::npos) << bad.message();
  EXPECT_FALSE(parse_train_config("[train]\ncomposition_blend = 101\n", "x.toml").ok());
}

}  // namespace
}  // namespace anim::train
