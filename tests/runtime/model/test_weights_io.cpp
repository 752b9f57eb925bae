// Weights I/O: reference .npy folders (strict, loud) and our own single-file format.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>

#include "runtime/core/npy.hpp"
#include "runtime/model/flowmdm.hpp"
#include "runtime/reference/reference_check.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kFix = std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference";

anim::model::FlowMDMConfig fixture_cfg() {
  auto m = anim::diffusion::load_fixture_model(kFix);
  EXPECT_TRUE(m.ok()) << m.message();
  return (*m)->config();
}

fs::path scratch(const std::string& name) {
  fs::path p = fs::path(ANIM_BINARY_DIR) / "test_scratch" / "model" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A copy of params/ (symlinks) we can break.
fs::path params_copy(const std::string& name) {
  auto dir = scratch(name);
  for (const auto& e : fs::directory_iterator(kFix + "/params"))
    fs::create_symlink(e.path(), dir / e.path().filename());
  return dir;
}

TEST(WeightsIO, ReferenceNpyLoadsAllAndReportsProblemsLoudly) {
  at::set_num_threads(1);
  anim::model::FlowMDM m(fixture_cfg());
  ASSERT_TRUE(anim::model::load_reference_npy_params(m, kFix + "/params").is_ok());

  auto missing = params_copy("missing");
  fs::remove(missing / "seqTransEncoder.attn_layers.layers.2.1.to_k.weight.npy");
  float junk[3] = {1, 2, 3};
  ASSERT_TRUE(anim::npy::write((missing / "bogus.layer.weight.npy").string(), {3}, junk).is_ok());
  // Fixed tables of the reference are tolerated.
  ASSERT_TRUE(
      anim::npy::write((missing / "sequence_pos_encoder.pe.npy").string(), {3}, junk).is_ok());
  auto s = anim::model::load_reference_npy_params(m, missing.string());
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("missing: seqTransEncoder.attn_layers.layers.2.1.to_k.weight"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("unexpected: bogus.layer.weight"), std::string::npos);
  EXPECT_EQ(s.message().find("sequence_pos_encoder.pe"), std::string::npos) << s.message();

  auto shape = params_copy("shape");
  fs::remove(shape / "embed_text.weight.npy");
  std::vector<float> w(32 * 128, 0.f);
  ASSERT_TRUE(anim::npy::write((shape / "embed_text.weight.npy").string(), {32, 128}, w).is_ok());
  auto s2 = anim::model::load_reference_npy_params(m, shape.string());
  ASSERT_FALSE(s2.is_ok());
  EXPECT_NE(s2.message().find("shape mismatch: embed_text.weight"), std::string::npos)
      << s2.message();
  EXPECT_FALSE(anim::model::load_reference_npy_params(m, "/nonexistent/dir").is_ok());
}

TEST(WeightsIO, SaveLoadRoundTripIsBitExact) {
  at::set_num_threads(1);
  auto cfg = fixture_cfg();
  anim::model::FlowMDM a(cfg);
  ASSERT_TRUE(anim::model::load_reference_npy_params(a, kFix + "/params").is_ok());
  a->eval();
  const auto path = (scratch("roundtrip") / "w.animw").string();
  ASSERT_TRUE(anim::model::save_weights(a, path).is_ok());
  auto b = anim::model::load_model(path);
  ASSERT_TRUE(b.ok()) << b.message();
  torch::NoGradGuard ng;
  auto emb = torch::randn({2, cfg.clip_dim});
  auto c = anim::model::make_composition_conditions({7, 9}, emb);
  auto x = torch::randn({1, 16, cfg.input_feats});
  auto t = torch::full({1}, 321, torch::kLong);
  EXPECT_TRUE(torch::equal(a->forward(x, t, c, torch::ones({1})),
                           (*b)->forward(x, t, c, torch::ones({1}))));

  // Architecture mismatch and corruption are errors, not crashes.
  auto other = cfg;
  other.latent_dim = 64;
  anim::model::FlowMDM wrong(other);
  auto s = anim::model::load_weights(wrong, path);
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("architecture"), std::string::npos);
  auto bytes = fs::file_size(path);
  fs::resize_file(path, bytes / 2);
  EXPECT_FALSE(anim::model::load_model(path).ok());
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    o << "not a weights file";
  }
  auto r = anim::model::load_model(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("magic"), std::string::npos);
  EXPECT_FALSE(anim::model::load_model("/nonexistent/w.animw").ok());
}

}  // namespace
