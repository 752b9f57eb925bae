// The quick evaluation report end to end (CI): needs the dataset cache, the default model and the
// committed evaluator; skips with the reason otherwise. Checks the structure and that the GT rows
// are sane (the evaluator recognises real clips well above chance).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "runtime/eval/evaluator.hpp"
#include "runtime/eval/runner.hpp"
#include "tests/support/dataset_cache.hpp"

namespace fs = std::filesystem;
using namespace anim::eval;

namespace {
// Quick-mode options on the committed model, evaluator and protocol; the reason to skip when
// one of them (or the dataset cache) is missing, else empty.
std::string quick_options(RunOptions& o) {
  const std::string src = ANIM_SOURCE_DIR;
  o.dataset_dir = anim::test::dataset_dir();
  o.model_dir = src + "/models/default";
  o.evaluator_dir = src + "/models/evaluator";
  o.protocol_path = src + "/config/eval/protocol_v1.json";
  if (!fs::exists(o.dataset_dir + "/READY")) return "dataset cache " + o.dataset_dir + " missing";
  if (!fs::exists(o.model_dir + "/bundle.toml")) return "default model " + o.model_dir + " missing";
  if (!fs::exists(o.evaluator_dir + "/evaluator.json")) return "evaluator missing";
  if (!fs::exists(o.protocol_path)) return "protocol missing";
  apply_quick(o);
  return "";
}

}  // namespace

TEST(EvalQuick, ReportStructureAndSaneGtRows) {
  RunOptions o;
  if (const auto why = quick_options(o); !why.empty()) GTEST_SKIP() << why;
  o.max_compositions = 1;
  o.variants = {"bpe", "naive"};
  o.json_out = (fs::path(ANIM_BINARY_DIR) / "test_tmp" / "eval_quick.json").string();
  o.plot_out = (fs::path(ANIM_BINARY_DIR) / "test_tmp" / "eval_quick.png").string();
  fs::create_directories(fs::path(o.json_out).parent_path());
  std::ostringstream out, log;
  auto r = run_evaluation(o, out, log);
  ASSERT_TRUE(r.ok()) << r.message() << "\n" << log.str();
  const Json& report = r.value();
  ASSERT_TRUE(report.contains("rows"));
  const Json& rows = report.at("rows");
  ASSERT_TRUE(rows.is_array());
  // 3 scenarios x (GT + 2 variants).
  ASSERT_EQ(rows.size(), 9u) << out.str();
  auto ev = Evaluator::load(o.evaluator_dir);
  ASSERT_TRUE(ev.ok());
  const double chance = 1.0 / static_cast<double>(ev->config().contents.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const Json& row = rows.at(i);
    if (i % 3 == 0) {
      EXPECT_EQ(row.at("row").get<std::string>(), "GT");  // GT first in every scenario
      const double acc = row.at("acc_content").at("mean").get<double>();
      if (row.at("scenario").get<std::string>() != "extrapolation") {
        EXPECT_GT(acc, 3 * chance) << out.str();
      }
      EXPECT_GT(row.at("pj").at("mean").get<double>(), 0.0);
    }
    for (const char* k :
         {"acc_content", "acc_style", "fid", "diversity", "tr_fid", "tr_diversity", "pj", "auj"}) {
      ASSERT_TRUE(row.contains(k)) << k;
      EXPECT_TRUE(std::isfinite(row.at(k).at("mean").get<double>())) << k;
    }
    EXPECT_EQ(row.at("jerk_curve").size(), 27u);
  }
  EXPECT_TRUE(fs::exists(o.json_out));
  EXPECT_GT(fs::file_size(o.plot_out), 1000u);
}

// An interrupted long run resumes: replications stored in the resume dir are loaded, not
// regenerated, and give the same table; a run with other settings refuses the directory; a
// corrupt replication file is generated again.
TEST(EvalQuick, ResumeDirReusesReplicationsAndRefusesOtherSettings) {
  RunOptions o;
  if (const auto why = quick_options(o); !why.empty()) GTEST_SKIP() << why;
  o.max_compositions = 1;
  o.max_segments = 3;
  o.reps = 2;
  o.variants = {"bpe"};
  o.scenarios = {"in-distribution"};
  o.resume_dir = (fs::path(ANIM_BINARY_DIR) / "test_tmp" / "eval_resume").string();
  fs::remove_all(o.resume_dir);

  std::ostringstream out1, log1;
  auto first = run_evaluation(o, out1, log1);
  ASSERT_TRUE(first.ok()) << first.message() << "\n" << log1.str();
  ASSERT_EQ(first->at("rows").size(), 2u) << out1.str();  // GT + bpe/10, one scenario
  const std::string rep1 = o.resume_dir + "/in-distribution/bpe-10/rep-1.json";
  ASSERT_TRUE(fs::exists(rep1)) << log1.str();
  EXPECT_EQ(log1.str().find("loaded from"), std::string::npos);

  // Simulate an interruption after the first replication of bpe/10.
  fs::remove(rep1);
  std::ostringstream out2, log2;
  auto second = run_evaluation(o, out2, log2);
  ASSERT_TRUE(second.ok()) << second.message();
  EXPECT_NE(log2.str().find("bpe/10 rep 1/2 loaded from"), std::string::npos) << log2.str();
  EXPECT_NE(log2.str().find("bpe/10 rep 2/2 done"), std::string::npos) << log2.str();
  for (size_t i = 0; i < 2; ++i) {
    for (const char* k : {"acc_content", "fid", "tr_fid", "pj", "auj"}) {
      EXPECT_NEAR(first->at("rows").at(i).at(k).at("mean").get<double>(),
                  second->at("rows").at(i).at(k).at("mean").get<double>(), 1e-9)
          << "row " << i << " " << k;
    }
  }

  // A corrupt stored replication is not trusted.
  { std::ofstream(rep1) << "{ not json"; }
  std::ostringstream out3, log3;
  auto third = run_evaluation(o, out3, log3);
  ASSERT_TRUE(third.ok()) << third.message();
  EXPECT_NE(log3.str().find("unreadable"), std::string::npos) << log3.str();

  // Explicit rows address the same stored replications: nothing is generated again.
  RunOptions by_rows = o;
  by_rows.variants = {"bpe"};
  by_rows.rows = {{"bpe", 10}};
  std::ostringstream out5, log5;
  auto again = run_evaluation(by_rows, out5, log5);
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(log5.str().find("done"), std::string::npos) << log5.str();
  EXPECT_NE(log5.str().find("bpe/10 rep 2/2 loaded from"), std::string::npos) << log5.str();

  // Stored-only tabulates part of a run without generating: with one replication removed the
  // row holds the other one and says so; a row with none stored is left out.
  fs::remove(rep1);
  RunOptions stored = o;
  stored.stored_only = true;
  stored.rows = {{"bpe", 10}, {"ape", 10}};
  std::ostringstream out6, log6;
  auto part = run_evaluation(stored, out6, log6);
  ASSERT_TRUE(part.ok()) << part.message();
  EXPECT_EQ(log6.str().find("done"), std::string::npos) << log6.str();
  ASSERT_EQ(part->at("rows").size(), 2u) << out6.str();  // GT + bpe/10; ape/10 has nothing
  EXPECT_EQ(part->at("rows").at(1).at("reps").get<int>(), 1);
  EXPECT_NE(out6.str().find("bpe/10 1/2"), std::string::npos) << out6.str();
  EXPECT_FALSE(fs::exists(rep1));
  RunOptions no_dir = stored;
  no_dir.resume_dir.clear();
  auto refused_dir = run_evaluation(no_dir, out6, log6);
  ASSERT_FALSE(refused_dir.ok());
  EXPECT_NE(refused_dir.message().find("--resume-dir"), std::string::npos);

  // Other settings: refused, naming what differs.
  RunOptions other = o;
  other.guidance = 2.5;
  std::ostringstream out4, log4;
  auto refused = run_evaluation(other, out4, log4);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("guidance"), std::string::npos) << refused.message();
  // A jump-guard override is part of the identity in both directions: given now but not then,
  // or given then (as in this edited run.json) but not now.
  RunOptions guarded = o;
  guarded.jump_guard = 0.0;
  auto refused_guard = run_evaluation(guarded, out4, log4);
  ASSERT_FALSE(refused_guard.ok());
  EXPECT_NE(refused_guard.message().find("jump_guard"), std::string::npos)
      << refused_guard.message();
  {
    const std::string id_path = o.resume_dir + "/run.json";
    std::ifstream in(id_path);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto brace = text.find('{');
    ASSERT_NE(brace, std::string::npos) << text;
    text.insert(brace + 1, "\"jump_guard\": 0.0, ");
    std::ofstream(id_path) << text;
  }
  auto dropped_guard = run_evaluation(o, out4, log4);
  ASSERT_FALSE(dropped_guard.ok());
  EXPECT_NE(dropped_guard.message().find("jump_guard"), std::string::npos)
      << dropped_guard.message();

  RunOptions wide = o;
  wide.resume_dir.clear();
  wide.attention_window = 500;
  auto too_wide = run_evaluation(wide, out4, log4);
  ASSERT_FALSE(too_wide.ok());
  EXPECT_NE(too_wide.message().find("rpe_horizon"), std::string::npos) << too_wide.message();

  RunOptions bad = o;
  bad.scenarios = {"in-distrib"};
  auto unknown = run_evaluation(bad, out4, log4);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("out-of-distribution"), std::string::npos) << unknown.message();
}
