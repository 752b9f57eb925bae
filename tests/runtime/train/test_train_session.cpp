#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <filesystem>
#include <sstream>

#include "runtime/model/device.hpp"
#include "runtime/train/session.hpp"
#include "runtime/train/trainer.hpp"
#include "tests/runtime/train/test_train_helpers.hpp"

namespace anim::train {
namespace {

namespace fs = std::filesystem;

TEST(MaskedL2, IgnoresPaddedFrames) {
  auto x = torch::zeros({2, 3, 2});
  auto y = torch::zeros({2, 3, 2});
  y[0][0] = torch::tensor({1.0f, 1.0f});      // valid frame, error 1 per feature
  y[0][2] = torch::tensor({100.0f, 100.0f});  // padded frame: must not count
  auto mask = torch::tensor({true, true, false, true, true, true}).reshape({2, 3});
  // sample 0: 2 / (2 frames * 2 feats) = 0.5; sample 1: 0 -> mean 0.25
  EXPECT_NEAR(TrainingSession::masked_l2(x, y, mask).item<double>(), 0.25, 1e-7);
}

TEST(CropSampler, CropsWithinBoundsAndDeterministic) {
  ClipSet set;
  set.feature_dim = 3;
  std::vector<std::vector<float>> store;
  for (int c = 0; c < 3; ++c) store.push_back(testing::synthetic_features(c, 20 + 50 * c, 3));
  for (int c = 0; c < 3; ++c)
    set.clips.push_back({"c" + std::to_string(c),
                         store[static_cast<size_t>(c)].data(),
                         20 + 50 * c,
                         {"walk", "a person walks forward"},
                         "walk"});
  CropSampler s(set, 30, 60);
  std::mt19937_64 r1(5), r2(5);
  for (int it = 0; it < 20; ++it) {
    auto a = s.next(6, r1);
    auto b = s.next(6, r2);
    EXPECT_TRUE(torch::equal(a.x0, b.x0));
    EXPECT_EQ(a.texts, b.texts);
    ASSERT_EQ(a.lengths.size(), 6u);
    for (size_t i = 0; i < 6; ++i) {
      EXPECT_LE(a.lengths[i], 60);
      EXPECT_GE(a.lengths[i], 20);  // the 20-frame clip is used whole
      EXPECT_EQ(a.mask[static_cast<int64_t>(i)].sum().item<int64_t>(), a.lengths[i]);
      // padding is zero
      if (a.lengths[i] < a.x0.size(1)) {
        EXPECT_EQ(a.x0[static_cast<int64_t>(i)][a.lengths[i]].abs().sum().item<float>(), 0.0f);
      }
    }
  }
}

// Groups of 9 clips and 1 clip: with content_balance 1 each group is drawn half the time, with 0
// the lone clip a tenth; resampling with the same seed gives the same picks.
TEST(CropSampler, ContentBalanceEvensOutGroups) {
  ClipSet set;
  set.feature_dim = 1;
  std::vector<float> feats(40, 0.0f);
  for (int c = 0; c < 10; ++c)
    set.clips.push_back({"c" + std::to_string(c),
                         feats.data(),
                         40,
                         {c == 9 ? "kick" : "walk"},
                         c == 9 ? "kick" : "walk"});
  auto share_of_kick = [&](double balance, uint64_t seed) {
    CropSampler s(set, 30, 40, balance);
    std::mt19937_64 rng(seed);
    int kicks = 0, n = 0;
    for (int it = 0; it < 200; ++it)
      for (const auto& t : s.next(20, rng).texts) {
        kicks += t == "kick";
        ++n;
      }
    return static_cast<double>(kicks) / n;
  };
  EXPECT_NEAR(share_of_kick(0.0, 3), 0.1, 0.02);
  EXPECT_NEAR(share_of_kick(1.0, 3), 0.5, 0.03);
  const double half = share_of_kick(0.5, 3);  // 1/(1 + 9/3) = 0.25
  EXPECT_NEAR(half, 0.25, 0.03);
  EXPECT_EQ(half, share_of_kick(0.5, 3));
}

// The learning check: a tiny model learns one clip until the loss is < 25 % of the start.
// (A 1-layer d=64 model with uniform t plateaus near 21 % after 1,200 steps: measured 0.193 vs
// a start of 0.907; an untrained or broken model stays near 100 %.)
TEST(TrainingSession, OverfitsOneClip) {
  auto cfg = testing::tiny_config();
  const testing::OneClip clip(60, cfg.model.input_feats);
  const ClipSet& set = clip.set;
  cfg.optim.min_crop = 60;
  TrainingSession s(cfg, testing::tiny_vocabulary(), set, nullptr);
  double first = 0, last = 0;
  const int n = 1200, window = 20;
  for (int i = 0; i < n; ++i) {
    const double l = s.step().loss;
    ASSERT_TRUE(std::isfinite(l));
    if (i < window) first += l / window;
    if (i >= n - window) last += l / window;
  }
  EXPECT_LT(last, 0.25 * first) << "first " << first << " last " << last;
}

// Stop after k steps, checkpoint, continue in a fresh session: identical to an uninterrupted run.
TEST(TrainingSession, ResumeIsExact) {
  auto cfg = testing::tiny_config();
  cfg.model.dropout = 0.1;
  cfg.model.layer_dropout = 0.1;  // exercise torch RNG restore
  ClipSet set;
  set.feature_dim = cfg.model.input_feats;
  std::vector<std::vector<float>> store;
  for (int c = 0; c < 3; ++c) store.push_back(testing::synthetic_features(c, 90, 12));
  for (int c = 0; c < 3; ++c)
    set.clips.push_back({"c",
                         store[static_cast<size_t>(c)].data(),
                         90,
                         {"walk", "a person waves their right hand"},
                         "walk"});
  std::vector<double> straight;
  {
    TrainingSession s(cfg, testing::tiny_vocabulary(), set, &set);
    for (int i = 0; i < 6; ++i) straight.push_back(s.step().loss);
  }
  const auto dir = (fs::temp_directory_path() / "anim_train_resume_test").string();
  fs::remove_all(dir);
  {
    TrainingSession s(cfg, testing::tiny_vocabulary(), set, &set);
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(s.step().loss, straight[static_cast<size_t>(i)]);
    ASSERT_TRUE(s.save_state(dir).is_ok());
    for (int i = 0; i < 5; ++i) s.step();  // diverge the in-memory state and global RNG
  }
  TrainingSession r(cfg, testing::tiny_vocabulary(), set, &set);
  auto st = r.load_state(dir);
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_EQ(r.steps_done(), 3);
  for (int i = 3; i < 6; ++i) EXPECT_DOUBLE_EQ(r.step().loss, straight[static_cast<size_t>(i)]);
  EXPECT_TRUE(std::isfinite(r.validate()));
  // A damaged checkpoint is an error, not a crash.
  fs::resize_file(dir + "/optimizer.pt", 10);
  TrainingSession bad(cfg, testing::tiny_vocabulary(), set, &set);
  EXPECT_FALSE(bad.load_state(dir).is_ok());
  EXPECT_FALSE(bad.load_state(dir + "/missing").is_ok());
  fs::remove_all(dir);
}

// A small checkpoint file that cannot be written (here /dev/full: every write fails with
// ENOSPC, but only once the stream's buffer is flushed) fails save_state, naming the file.
TEST(TrainingSession, SaveStateReportsFailedSmallFileWrites) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  auto cfg = testing::tiny_config();
  const testing::OneClip clip(60, cfg.model.input_feats);
  TrainingSession s(cfg, testing::tiny_vocabulary(), clip.set, nullptr);
  s.step();
  const auto dir = fs::temp_directory_path() / "anim_train_full_disk_test";
  for (const char* file : {"rng.txt", "state.toml", "train_config.toml"}) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    fs::create_symlink("/dev/full", dir / file);
    auto st = s.save_state(dir.string());
    EXPECT_FALSE(st.is_ok()) << file;
    EXPECT_NE(st.message().find(file), std::string::npos) << st.message();
  }
  fs::remove_all(dir);
}

// --init: the weights of a checkpoint, but step 0 and an untouched optimiser.
TEST(TrainingSession, LoadWeightsStartsAFreshRunFromTrainedWeights) {
  auto cfg = testing::tiny_config();
  const testing::OneClip clip(90, cfg.model.input_feats);
  const ClipSet& set = clip.set;
  const auto dir = (fs::temp_directory_path() / "anim_train_init_test").string();
  fs::remove_all(dir);
  double trained_val = 0;
  {
    TrainingSession s(cfg, testing::tiny_vocabulary(), set, &set);
    for (int i = 0; i < 40; ++i) s.step();
    trained_val = s.validate();
    ASSERT_TRUE(s.save_state(dir).is_ok());
  }
  TrainingSession fresh(cfg, testing::tiny_vocabulary(), set, &set);
  const double fresh_val = fresh.validate();
  TrainingSession init(cfg, testing::tiny_vocabulary(), set, &set);
  auto st = init.load_weights(dir);
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_EQ(init.steps_done(), 0);
  EXPECT_DOUBLE_EQ(init.validate(), trained_val);  // same weights, same fixed val batches
  EXPECT_LT(trained_val, fresh_val);
  EXPECT_FALSE(init.load_weights(dir + "/missing").is_ok());
  fs::remove_all(dir);
}

// --device cpu: a session given the CPU explicitly trains bit for bit like the default one
// (dropout, stochastic depth, EMA, a per-timestep weight and the velocity loss on), and its
// checkpoint resumes in a default session exactly.
TEST(TrainingSession, ExplicitCpuDeviceIsBitIdentical) {
  auto cfg = testing::tiny_config();
  cfg.model.dropout = 0.1;
  cfg.model.layer_dropout = 0.1;
  cfg.model.prediction = "v";
  cfg.optim.ema_decay = 0.9;
  cfg.optim.loss_weighting = "min_snr";
  cfg.optim.velocity_loss = 0.5;
  const testing::OneClip clip(90, cfg.model.input_feats);
  const ClipSet& set = clip.set;
  auto dev = model::parse_device("cpu");
  ASSERT_TRUE(dev.ok()) << dev.message();
  TrainingSession a(cfg, testing::tiny_vocabulary(), set, &set);
  std::vector<double> losses;
  for (int i = 0; i < 4; ++i) losses.push_back(a.step().loss);
  const double val = a.validate();
  TrainingSession b(cfg, testing::tiny_vocabulary(), set, &set, *dev);
  EXPECT_TRUE(b.device().is_cpu());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.step().loss, losses[static_cast<size_t>(i)]) << i;
  EXPECT_EQ(b.validate(), val);
  auto pa = a.model()->parameters(), pb = b.model()->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;

  const auto dir = (fs::temp_directory_path() / "anim_train_device_test").string();
  fs::remove_all(dir);
  ASSERT_TRUE(b.save_state(dir).is_ok());
  const double next = a.step().loss;
  TrainingSession r(cfg, testing::tiny_vocabulary(), set, &set);
  auto st = r.load_state(dir);
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_EQ(r.step().loss, next);
  fs::remove_all(dir);
}

// --device cuda on a LibTorch without CUDA: run_training refuses it before reading anything
// (the data folder here does not exist; the error is the device's).
TEST(TrainingSession, CudaDeviceIsRefusedUpFront) {
  if (torch::cuda::is_available())
    GTEST_SKIP() << "CUDA is usable in this build; TrainingSession.StepsOnCudaWhenAvailable runs";
  auto cfg = testing::tiny_config();
  cfg.data_dir = (fs::temp_directory_path() / "anim_no_such_dataset").string();
  TrainOptions o;
  o.out_dir = (fs::temp_directory_path() / "anim_train_cuda_refused").string();
  o.device = torch::Device(torch::kCUDA);
  std::ostringstream log;
  o.log = &log;
  auto r = run_training(cfg, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("cuda"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("CUDA"), std::string::npos) << r.message();
  EXPECT_EQ(r.message().find("dataset"), std::string::npos) << r.message();
  EXPECT_FALSE(fs::exists(o.out_dir));
}

// Only on a CUDA build with a GPU: parameters, optimiser moments and EMA live there, and the
// checkpoint holds CPU tensors that a CPU session loads.
TEST(TrainingSession, StepsOnCudaWhenAvailable) {
  if (!torch::cuda::is_available())
    GTEST_SKIP() << "no CUDA in this LibTorch (Debian's is CPU-only): the CUDA path is untested";
  auto cfg = testing::tiny_config();
  cfg.optim.ema_decay = 0.9;
  const testing::OneClip clip(90, cfg.model.input_feats);
  TrainingSession g(cfg, testing::tiny_vocabulary(), clip.set, &clip.set,
                    *model::parse_device("cuda"));
  for (int i = 0; i < 2; ++i) EXPECT_TRUE(std::isfinite(g.step().loss));
  for (const auto& p : g.model()->parameters()) EXPECT_TRUE(p.device().is_cuda());
  const auto dir = (fs::temp_directory_path() / "anim_train_cuda_test").string();
  fs::remove_all(dir);
  ASSERT_TRUE(g.save_state(dir).is_ok());
  TrainingSession c(cfg, testing::tiny_vocabulary(), clip.set, &clip.set);
  auto st = c.load_state(dir);
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_EQ(c.steps_done(), 2);
  EXPECT_TRUE(std::isfinite(c.step().loss));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace anim::train
