// Data-parallel training over c10d/Gloo (issue #19 item 9), two ranks on loopback as two threads
// of this process: the averaged update equals one process's update on the concatenated batch,
// rank 0's state reaches the others, a lost peer stops the survivor with an error, and
// run_training's roles (rank 0 saves, a stop on any rank stops all). Skips without Gloo.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <future>
#include <sstream>
#include <thread>

#include "runtime/train/collective.hpp"
#include "runtime/train/session.hpp"
#include "runtime/train/trainer.hpp"
#include "tests/runtime/train/test_train_helpers.hpp"
#include "tests/support/dataset_cache.hpp"

namespace anim::train {
namespace {

namespace fs = std::filesystem;

// A port nothing listens on right now (the kernel's pick for a socket bound to port 0).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

DistOptions dist(int world, int rank, int port, int timeout_s = 30) {
  DistOptions d;
  d.world_size = world;
  d.rank = rank;
  d.store_host = "127.0.0.1";
  d.store_port = port;
  d.timeout = std::chrono::seconds(timeout_s);
  return d;
}

// Both ranks' groups, joined concurrently (each join blocks until the other arrives).
std::pair<std::unique_ptr<Collective>, std::unique_ptr<Collective>> two_ranks(int timeout_s = 30) {
  const int port = free_port();
  auto r1 =
      std::async(std::launch::async, [&] { return connect_gloo(dist(2, 1, port, timeout_s)); });
  auto g0 = connect_gloo(dist(2, 0, port, timeout_s));
  auto g1 = r1.get();
  EXPECT_TRUE(g0.ok()) << g0.message();
  EXPECT_TRUE(g1.ok()) << g1.message();
  if (!g0.ok() || !g1.ok()) return {};
  return {std::move(*g0), std::move(*g1)};
}

// Rows [from, from + n) of a batch.
Batch rows(const Batch& b, int64_t from, int64_t n) {
  Batch r;
  r.x0 = b.x0.narrow(0, from, n).clone();
  r.mask = b.mask.narrow(0, from, n).clone();
  for (int64_t i = from; i < from + n; ++i) {
    r.texts.push_back(b.texts[static_cast<size_t>(i)]);
    r.lengths.push_back(b.lengths[static_cast<size_t>(i)]);
    r.valid_frames += b.lengths[static_cast<size_t>(i)];
  }
  return r;
}

struct StepInputs {
  Batch b;
  torch::Tensor t, noise, rpe, drop;
  StepInputs slice(int64_t from, int64_t n) const {
    return {rows(b, from, n), t.narrow(0, from, n), noise.narrow(0, from, n),
            rpe.narrow(0, from, n), drop.narrow(0, from, n)};
  }
};

// Four crops of one length (a batch-length sampler), fixed timesteps, noise and conditioning.
StepInputs make_inputs(const ClipSet& clips, uint64_t seed) {
  CropSampler s(clips, 30, 60);
  s.set_batch_length(true);
  std::mt19937_64 rng(seed);
  StepInputs in;
  in.b = s.next(4, rng);
  const int64_t B = in.b.x0.size(0);
  auto g = at::detail::createCPUGenerator(seed);
  in.t = torch::randint(0, 1000, {B}, g, torch::kLong);
  in.noise = torch::randn(in.b.x0.sizes(), g, torch::kFloat);
  in.rpe = torch::tensor({1.0f, 0.0f, 1.0f, 0.0f});
  in.drop = torch::tensor({false, false, true, false});
  return in;
}

std::vector<torch::Tensor> weights(TrainingSession& s) {
  std::vector<torch::Tensor> w;
  for (const auto& p : s.model()->parameters()) w.push_back(p.detach().clone());
  for (const auto& p : s.encoder().trainable_parameters()) w.push_back(p.detach().clone());
  return w;
}

// Largest relative difference |a - b| / (|b| + 1e-3) over all weights.
double max_rel_diff(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i)
    m = std::max(m, ((a[i] - b[i]).abs() / (b[i].abs() + 1e-3)).max().item<double>());
  return m;
}

TEST(ParseStoreAddress, HostAndPortOrAClearError) {
  DistOptions d;
  ASSERT_TRUE(parse_store_address("10.0.0.2:29501", &d));
  EXPECT_EQ(d.store_host, "10.0.0.2");
  EXPECT_EQ(d.store_port, 29501);
  ASSERT_TRUE(parse_store_address("[::1]:7000", &d));
  EXPECT_EQ(d.store_host, "::1");
  for (const char* bad : {"", "host", "host:", ":29500", "h:0", "h:65536", "h:12x"}) {
    const auto st = parse_store_address(bad, &d);
    EXPECT_FALSE(st) << bad;
    EXPECT_NE(st.message().find("--store"), std::string::npos) << st.message();
  }
}

class TwoRanks : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!gloo_available()) GTEST_SKIP() << "built without Gloo (libgloo-dev): not exercised";
  }
};

// The claim data-parallel training rests on: each rank's mean loss over its half, averaged
// over the ranks, is the mean over the whole batch, so the averaged gradients, and with them
// AdamW's updates, equal one process's on the concatenated batch. Two steps, so the second
// uses the optimiser state the first built.
TEST_F(TwoRanks, AveragedUpdateEqualsOneProcessOnTheConcatenatedBatch) {
  torch::set_num_threads(1);
  auto cfg = testing::tiny_config();
  testing::OneClip clip(200, 12);
  const auto in1 = make_inputs(clip.set, 11), in2 = make_inputs(clip.set, 12);

  TrainingSession whole(cfg, testing::tiny_vocabulary(), clip.set, nullptr);
  TrainingSession r0(cfg, testing::tiny_vocabulary(), clip.set, nullptr);
  TrainingSession r1(cfg, testing::tiny_vocabulary(), clip.set, nullptr);
  TrainingSession alone(cfg, testing::tiny_vocabulary(), clip.set, nullptr);
  ASSERT_EQ(max_rel_diff(weights(r0), weights(whole)), 0.0) << "same seed, same start";

  const auto w1 = whole.step_on(in1.b, in1.t, in1.noise, in1.rpe, in1.drop);
  whole.step_on(in2.b, in2.t, in2.noise, in2.rpe, in2.drop);

  auto [g0, g1] = two_ranks();
  ASSERT_TRUE(g0 && g1);
  r0.set_group(g0.get());
  r1.set_group(g1.get());
  StepStats s0;
  auto other = std::async(std::launch::async, [&] {
    r1.sync_from_root();
    const auto a = in1.slice(2, 2), b = in2.slice(2, 2);
    r1.step_on(a.b, a.t, a.noise, a.rpe, a.drop);
    r1.step_on(b.b, b.t, b.noise, b.rpe, b.drop);
  });
  r0.sync_from_root();
  const auto a = in1.slice(0, 2), b = in2.slice(0, 2);
  s0 = r0.step_on(a.b, a.t, a.noise, a.rpe, a.drop);
  r0.step_on(b.b, b.t, b.noise, b.rpe, b.drop);
  other.get();

  // Loss: the ranks' mean is the whole batch's; frames: their sum.
  EXPECT_NEAR(s0.loss, w1.loss, 1e-5 * std::abs(w1.loss));
  EXPECT_EQ(s0.valid_frames, in1.b.valid_frames);
  const auto ww = weights(whole);
  EXPECT_LT(max_rel_diff(weights(r0), ww), 1e-4);
  EXPECT_LT(max_rel_diff(weights(r1), ww), 1e-4);
  EXPECT_LT(max_rel_diff(weights(r0), weights(r1)), 1e-6) << "ranks apply the same update";
  // What the comparison can tell apart: one half alone updates differently.
  alone.step_on(a.b, a.t, a.noise, a.rpe, a.drop);
  alone.step_on(b.b, b.t, b.noise, b.rpe, b.drop);
  EXPECT_GT(max_rel_diff(weights(alone), ww), 1e-3);
}

// A rank that starts elsewhere (another seed, no optimiser state) takes rank 0's weights, EMA,
// AdamW moments, step and frame count; afterwards the ranks draw different batches.
TEST_F(TwoRanks, RankZerosStateReachesTheOthers) {
  torch::set_num_threads(1);
  auto cfg0 = testing::tiny_config();
  cfg0.optim.ema_decay = 0.9;
  auto cfg1 = cfg0;
  cfg1.optim.seed = 99;
  testing::OneClip clip(200, 12);
  TrainingSession r0(cfg0, testing::tiny_vocabulary(), clip.set, nullptr);
  TrainingSession r1(cfg1, testing::tiny_vocabulary(), clip.set, nullptr);
  for (int i = 0; i < 3; ++i) r0.step();  // alone: optimiser state, EMA and step 3
  ASSERT_GT(max_rel_diff(weights(r1), weights(r0)), 1e-3);

  auto [g0, g1] = two_ranks();
  ASSERT_TRUE(g0 && g1);
  r0.set_group(g0.get());
  r1.set_group(g1.get());
  auto other = std::async(std::launch::async, [&] { r1.sync_from_root(); });
  r0.sync_from_root();
  other.get();
  EXPECT_EQ(max_rel_diff(weights(r1), weights(r0)), 0.0);
  EXPECT_EQ(r1.steps_done(), 3);
  EXPECT_EQ(r1.frames_seen(), r0.frames_seen());
  r0.swap_ema();
  r1.swap_ema();
  EXPECT_EQ(max_rel_diff(weights(r1), weights(r0)), 0.0) << "EMA";
  r0.swap_ema();
  r1.swap_ema();
  // Same moments: the next joint steps keep the ranks identical.
  auto next = std::async(std::launch::async, [&] {
    for (int i = 0; i < 2; ++i) r1.step();
  });
  for (int i = 0; i < 2; ++i) r0.step();
  next.get();
  EXPECT_LT(max_rel_diff(weights(r1), weights(r0)), 1e-6);
}

// A peer that leaves: the survivor's next collective throws (Gloo sees the closed connection or
// the timeout) instead of hanging.
TEST_F(TwoRanks, LostPeerMakesTheCollectiveThrow) {
  auto [g0, g1] = two_ranks(/*timeout_s=*/3);
  ASSERT_TRUE(g0 && g1);
  g1.reset();
  auto flat = torch::ones({16});
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_ANY_THROW(g0->all_reduce_sum(flat));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

TEST_F(TwoRanks, JoiningRefusesABadRankAndTimesOutAlone) {
  const auto bad = connect_gloo(dist(2, 2, free_port()));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("--rank 2"), std::string::npos) << bad.message();
  const auto alone = connect_gloo(dist(2, 0, free_port(), /*timeout_s=*/2));
  ASSERT_FALSE(alone.ok());
  EXPECT_NE(alone.message().find("cannot join the training group"), std::string::npos)
      << alone.message();
}

// run_training's roles on the dataset cache: rank 0 writes the checkpoints, rank 1 nothing; a
// stop request on rank 1 stops both at the same step, rank 0 saving it.
TEST_F(TwoRanks, RunTrainingRankZeroSavesAndAStopOnAnyRankStopsAll) {
  if (!fs::exists(test::dataset_dir() + "/READY"))
    GTEST_SKIP() << "no dataset cache at " << test::dataset_dir();
  auto cfg = testing::tiny_config();
  cfg.data_dir = test::dataset_dir();
  cfg.optim.steps = 1000;
  cfg.optim.val_every = 0;
  const fs::path out0 = fs::temp_directory_path() / "anim_dist_rank0";
  const fs::path out1 = fs::temp_directory_path() / "anim_dist_rank1";
  fs::remove_all(out0);
  fs::remove_all(out1);
  auto [g0, g1] = two_ranks();
  ASSERT_TRUE(g0 && g1);
  std::atomic<bool> stop1{false}, stop0{false};
  std::ostringstream log0, log1;
  auto rank1 = std::async(std::launch::async, [&] {
    TrainOptions o;
    o.out_dir = out1.string();
    o.group = g1.get();
    o.stop = &stop1;
    o.log = &log1;
    return run_training(cfg, o);
  });
  TrainOptions o;
  o.out_dir = out0.string();
  o.group = g0.get();
  o.stop = &stop0;
  o.log = &log0;
  std::thread stopper([&] {
    // Rank 0 writes its train_config.toml just before the joint steps begin.
    for (int i = 0; i < 600 && !fs::exists(out0 / "train_config.toml"); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::this_thread::sleep_for(std::chrono::seconds(2));
    stop1.store(true);  // only rank 1 is asked
  });
  auto r0 = run_training(cfg, o);
  stopper.join();
  auto r1 = rank1.get();
  ASSERT_TRUE(r0.ok()) << r0.message() << "\n" << log0.str();
  ASSERT_TRUE(r1.ok()) << r1.message() << "\n" << log1.str();
  EXPECT_GT(r0->step, 0);
  EXPECT_EQ(r0->step, r1->step) << "both stop at the same step";
  EXPECT_FALSE(r0->checkpoint_dir.empty());
  EXPECT_TRUE(fs::exists(r0->checkpoint_dir));
  EXPECT_FALSE(fs::exists(out1)) << "rank 1 writes nothing";
  EXPECT_NE(log0.str().find("data-parallel: 2 ranks"), std::string::npos) << log0.str();
  fs::remove_all(out0);
}

}  // namespace
}  // namespace anim::train
