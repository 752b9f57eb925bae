// run_training on the dataset cache with a tiny model: checkpoint bookkeeping under failed
// writes, resume fallback and compatibility checks, stop signals. Skips without the cache.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "runtime/model/flowmdm.hpp"
#include "runtime/train/trainer.hpp"
#include "tests/runtime/train/test_train_helpers.hpp"
#include "tests/support/dataset_cache.hpp"

namespace anim::train {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class RunTraining : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(test::dataset_dir() + "/READY"))
      GTEST_SKIP() << "no dataset cache at " << test::dataset_dir();
    out_ = fs::temp_directory_path() /
           ("anim_trainer_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(out_);
    cfg_ = testing::tiny_config();
    cfg_.data_dir = test::dataset_dir();
    cfg_.optim.steps = 100;  // never reached: no final bundle export
    cfg_.optim.keep_checkpoints = 3;
  }
  void TearDown() override {
    if (!out_.empty()) fs::remove_all(out_);
  }
  // One step of training (a new run, or --resume), with its log in `log_`.
  Result<TrainSummary> run(bool resume, const TrainConfig* cfg = nullptr) {
    TrainOptions o;
    o.out_dir = out_.string();
    o.resume = resume;
    o.max_steps = 1;
    log_.str("");
    o.log = &log_;
    return run_training(cfg ? *cfg : cfg_, o);
  }
  fs::path ckpt(int64_t step) const {
    std::ostringstream n;
    n << "step-" << std::setw(9) << std::setfill('0') << step;
    return out_ / "checkpoints" / n.str();
  }

  fs::path out_;
  TrainConfig cfg_;
  std::ostringstream log_;
};

// A LATEST that could not be written must fail the run, not leave an empty pointer behind.
TEST_F(RunTraining, UnwritableLatestIsAnError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  fs::create_directories(out_ / "checkpoints");
  fs::create_symlink("/dev/full", out_ / "checkpoints" / "LATEST.tmp");  // ENOSPC on write
  auto r = run(false);
  ASSERT_FALSE(r.ok()) << log_.str();
  EXPECT_NE(r.message().find("LATEST"), std::string::npos) << r.message();
}

// A checkpoint damaged by an earlier unnoticed failed write (empty state.toml): --resume goes
// back to the newest checkpoint that loads, says so, and moves the broken one aside.
TEST_F(RunTraining, ResumeFallsBackFromBrokenLatest) {
  ASSERT_TRUE(run(false).ok()) << log_.str();
  auto second = run(true);
  ASSERT_TRUE(second.ok()) << second.message();
  ASSERT_EQ(second->step, 2);
  std::ofstream(ckpt(2) / "state.toml", std::ios::trunc).close();
  auto third = run(true);
  ASSERT_TRUE(third.ok()) << third.message();
  EXPECT_NE(log_.str().find("warning"), std::string::npos) << log_.str();
  EXPECT_NE(log_.str().find("resumed from " + ckpt(1).string() + " at step 1"), std::string::npos)
      << log_.str();
  EXPECT_EQ(third->step, 2);
  EXPECT_EQ(read_text(out_ / "checkpoints" / "LATEST"), "step-000000002\n");
  EXPECT_TRUE(fs::exists(ckpt(2) / "state.toml"));
  EXPECT_GT(fs::file_size(ckpt(2) / "state.toml"), 0u);
  EXPECT_TRUE(fs::exists(ckpt(2).string() + ".broken"));  // kept for inspection, not pruned
}

// Checkpoints record the dataset they were trained on; resuming on another one is refused.
TEST_F(RunTraining, ResumeRefusesADifferentNormalisation) {
  ASSERT_TRUE(run(false).ok()) << log_.str();
  const fs::path fp = ckpt(1) / "dataset.toml";
  ASSERT_TRUE(fs::exists(fp));
  std::string text = read_text(fp);
  const auto at = text.find("fnv1a64:", text.find("normalisation"));
  ASSERT_NE(at, std::string::npos) << text;
  const std::string old_value = text.substr(at, 24);  // "fnv1a64:" + 16 hex digits
  text.replace(at, 24, "fnv1a64:0123456789abcdef");
  std::ofstream(fp, std::ios::trunc) << text;
  auto r = run(true);
  ASSERT_FALSE(r.ok()) << log_.str();
  EXPECT_NE(r.message().find("fnv1a64:0123456789abcdef"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find(old_value), std::string::npos) << r.message();
}

// A checkpoint from before dataset.toml existed: its bundle's mean.npy is compared instead,
// with a warning; a different one is refused, the same one resumes.
TEST_F(RunTraining, ResumeChecksOldCheckpointsByTheirMeanAndStd) {
  ASSERT_TRUE(run(false).ok()) << log_.str();
  fs::remove(ckpt(1) / "dataset.toml");
  fs::copy_file(ckpt(1) / "mean.npy", out_ / "mean.npy");
  {
    std::fstream f(ckpt(1) / "mean.npy", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-4, std::ios::end);
    const float x = 123.0f;
    f.write(reinterpret_cast<const char*>(&x), sizeof x);
  }
  auto r = run(true);
  ASSERT_FALSE(r.ok()) << log_.str();
  EXPECT_NE(r.message().find("normalisation"), std::string::npos) << r.message();
  fs::copy_file(out_ / "mean.npy", ckpt(1) / "mean.npy", fs::copy_options::overwrite_existing);
  auto ok = run(true);
  ASSERT_TRUE(ok.ok()) << ok.message();
  EXPECT_NE(log_.str().find("warning"), std::string::npos) << log_.str();
  EXPECT_EQ(ok->step, 2);
}

// 2 heads x 32 and 4 heads x 16 have the same weight shapes, so only the config tells them apart.
TEST_F(RunTraining, ResumeRefusesADifferentArchitecture) {
  ASSERT_TRUE(run(false).ok()) << log_.str();
  auto other = cfg_;
  other.model.heads = 4;
  other.model.dim_head = 16;
  auto r = run(true, &other);
  ASSERT_FALSE(r.ok()) << log_.str();
  EXPECT_NE(r.message().find("model.heads"), std::string::npos) << r.message();
  other = cfg_;
  other.optim.lr = 5e-4;  // the recipe may change on resume
  auto ok = run(true, &other);
  EXPECT_TRUE(ok.ok()) << ok.message();
}

// Issue #19 item 3: a run of another diffusion_steps may start from these weights (--init: the
// T = 50 fine-tune of a T = 1000 bundle, one step of it here) but not continue this run.
TEST_F(RunTraining, DiffusionStepsChangeNeedsInitNotResume) {
  ASSERT_TRUE(run(false).ok()) << log_.str();
  auto t50 = cfg_;
  t50.model.diffusion_steps = 50;
  t50.sampling.steps = 20;
  auto r = run(true, &t50);
  ASSERT_FALSE(r.ok()) << log_.str();
  EXPECT_NE(r.message().find("model.diffusion_steps 1000 in the checkpoint vs 50 now"),
            std::string::npos)
      << r.message();

  const fs::path init_out = out_.string() + "_t50";
  fs::remove_all(init_out);
  TrainOptions o;
  o.out_dir = init_out.string();
  o.init_from = ckpt(1).string();
  o.max_steps = 1;
  log_.str("");
  o.log = &log_;
  auto ok = run_training(t50, o);
  ASSERT_TRUE(ok.ok()) << ok.message() << "\n" << log_.str();
  EXPECT_NE(log_.str().find("diffusion_steps 1000 in those weights, 50 now"), std::string::npos)
      << log_.str();
  auto w = model::read_weights_config(
      (init_out / "checkpoints" / "step-000000001" / "denoiser.animw").string());
  ASSERT_TRUE(w.ok()) << w.message();
  EXPECT_EQ(w->diffusion_steps, 50);
  fs::remove_all(init_out);
}

// An SSH disconnect (SIGHUP) stops the run like Ctrl-C, unless nohup made it ignore SIGHUP;
// a vanished log pipe (SIGPIPE) does not kill it.
TEST(StopHandlers, HangupStopsUnlessIgnoredAndBrokenPipeIsHarmless) {
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigaction(SIGHUP, &ign, nullptr);  // as under nohup
  const auto& stop = install_stop_handlers();
  std::raise(SIGHUP);
  EXPECT_FALSE(stop.load());
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigaction(SIGHUP, &dfl, nullptr);
  install_stop_handlers();
  std::raise(SIGPIPE);  // the default action would end the test here
  EXPECT_FALSE(stop.load());
  std::raise(SIGHUP);
  EXPECT_TRUE(stop.load());
}

}  // namespace
}  // namespace anim::train
