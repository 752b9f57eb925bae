#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "runtime/generate/bundle.hpp"
#include "runtime/generate/bundle_average.hpp"
#include "runtime/generate/generator.hpp"
#include "runtime/text/from_phrases.hpp"

namespace anim::generate {
namespace {

namespace fs = std::filesystem;

// A random tiny model with the real Bandai layout and the phrase vocabulary: enough to test
// the file format and the generation path (not motion quality).
class BundleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(0);
    dir_ =
        (fs::temp_directory_path() / ("anim_bundle_test_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    auto lay = skeleton::layout_by_name("bandai");
    ASSERT_TRUE(lay.ok()) << lay.message();
    layout_ = *lay;
    model::FlowMDMConfig mc;
    mc.input_feats = layout_.dim;
    mc.latent_dim = 32;
    mc.num_layers = 1;
    mc.heads = 2;
    mc.dim_head = 16;
    mc.ff_size = 64;
    mc.clip_dim = 16;
    mc.rotary_dim = 8;
    model_ = model::FlowMDM(mc);
    model_->eval();
    auto vocab = text::vocabulary_from_phrases();
    ASSERT_TRUE(vocab.ok()) << vocab.message();
    text::LearnedEncoderConfig tc;
    tc.embed_dim = 16;
    tc.hidden_dim = 16;
    tc.out_dim = 16;
    tc.layers = 0;
    encoder_ = std::make_unique<text::LearnedTextEncoder>(*vocab, tc);
    encoder_->set_training(false);
    mean_.assign(static_cast<size_t>(layout_.dim), 0.0f);
    std_.assign(static_cast<size_t>(layout_.dim), 0.05f);
    auto st = write_bundle(dir_, contents());
    ASSERT_TRUE(st.is_ok()) << st.message();
  }
  void TearDown() override { fs::remove_all(dir_); }

  BundleContents contents() {
    BundleContents c;
    c.layout_name = "bandai";
    c.skeleton = &layout_.skeleton;
    c.mean = &mean_;
    c.std = &std_;
    c.model = &model_;
    c.encoder = encoder_.get();
    c.sampling.steps = 4;
    c.sampling.eta = 0.75;
    c.sampling.condition_blend = 6;
    c.sampling.attention_window = 7;
    c.sampling.attention_window_min_t = 250;
    c.sampling.attention_full_zone = 9;
    c.sampling.jump_guard_speed = 11.5;
    c.sampling.jump_guard_deviation = 0.25;
    c.training = {{"steps", "0"}, {"note", "test"}};
    return c;
  }

  std::string dir_;
  skeleton::FeatureLayout layout_;
  model::FlowMDM model_{nullptr};
  std::unique_ptr<text::LearnedTextEncoder> encoder_;
  std::vector<float> mean_, std_;
};

TEST_F(BundleTest, RoundTrip) {
  auto b = load_bundle(dir_);
  ASSERT_TRUE(b.ok()) << b.message();
  EXPECT_EQ((*b)->fps, 30);
  EXPECT_EQ((*b)->feature_dim(), layout_.dim);
  EXPECT_EQ((*b)->skeleton.names, layout_.skeleton.names);
  EXPECT_EQ((*b)->sampling.steps, 4);
  EXPECT_EQ((*b)->sampling.eta, 0.75);
  EXPECT_EQ((*b)->sampling.condition_blend, 6);
  EXPECT_EQ(Generator(*b).condition_blend(), 6);
  const auto o = Generator(*b).default_options();
  EXPECT_EQ(o.attention_window, 7);
  EXPECT_EQ(o.attention_window_min_t, 250);
  EXPECT_EQ(o.attention_full_zone, 9);
  EXPECT_EQ((*b)->sampling.jump_guard_speed, 11.5);
  EXPECT_EQ(Generator(*b).jump_guard_speed(), 11.5);
  EXPECT_EQ((*b)->sampling.jump_guard_deviation, 0.25);
  EXPECT_EQ(Generator(*b).jump_guard_deviation(), 0.25);
  EXPECT_EQ((*b)->training.at("note"), "test");
  torch::NoGradGuard ng;
  auto e1 = encoder_->encode({"wave right hand"});
  auto e2 = (*b)->encoder->encode({"wave right hand"});
  EXPECT_TRUE(torch::allclose(e1, e2));
  auto x = torch::randn({1, 20, layout_.dim});
  auto t = torch::tensor({500}, torch::kLong);
  model::Conditions c;
  c.text_embeddings = e1;
  auto y1 = model_->forward(x, t, c, torch::ones({1}));
  auto y2 = (*b)->model->forward(x, t, c, torch::ones({1}));
  EXPECT_TRUE(torch::allclose(y1, y2));
}

// Issue #19 item 3: a T = 50 model keeps its diffusion_steps through the bundle (weight header
// and bundle.toml), samples with the bundle's 4 steps, and a bundle asking for more sampler
// steps than the model has, or whose bundle.toml disagrees with the weights, is refused.
TEST_F(BundleTest, DiffusionStepsRoundTripAndLimitTheSampler) {
  auto mc = model_->config();
  mc.diffusion_steps = 50;
  model::FlowMDM m50(mc);
  m50->eval();
  const std::string d = dir_ + "_t50";
  fs::remove_all(d);
  auto c = contents();
  c.model = &m50;
  ASSERT_TRUE(write_bundle(d, c).is_ok());
  auto b = load_bundle(d);
  ASSERT_TRUE(b.ok()) << b.message();
  EXPECT_EQ((*b)->model->config().diffusion_steps, 50);
  std::stringstream ss;
  ss << std::ifstream(fs::path(d) / "bundle.toml").rdbuf();
  const std::string toml = ss.str();
  EXPECT_NE(toml.find("diffusion_steps = 50"), std::string::npos) << toml;
  auto comp = Generator(*b).compose({{"walk", 24}}, Generator(*b).default_options());
  ASSERT_TRUE(comp.ok()) << comp.message();
  // The default (T = 1000) bundle writes no such key: its files are as before.
  std::stringstream ref;
  ref << std::ifstream(fs::path(dir_) / "bundle.toml").rdbuf();
  EXPECT_EQ(ref.str().find("diffusion_steps"), std::string::npos);

  auto edited = toml;
  edited.replace(edited.find("steps = 4"), 9, "steps = 60");
  std::ofstream(fs::path(d) / "bundle.toml") << edited;
  auto r = load_bundle(d);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("[sampling] steps 60 must be in [1, 50]"), std::string::npos)
      << r.message();
  edited = toml;
  edited.replace(edited.find("diffusion_steps = 50"), 20, "diffusion_steps = 40");
  std::ofstream(fs::path(d) / "bundle.toml") << edited;
  r = load_bundle(d);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("diffusion_steps 40"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("trained with 50"), std::string::npos) << r.message();
  fs::remove_all(d);
}

// The small text files stay in the stream buffer until close: a full disk (here /dev/full, which
// fails every write with ENOSPC) shows only there, and must not pass for a written bundle.
TEST_F(BundleTest, AFullDiskIsAnError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const fs::path d = dir_ + "_full";
  fs::remove_all(d);
  fs::create_directories(d);
  fs::create_symlink("/dev/full", d / "skeleton.toml.tmp");
  auto st = write_bundle(d.string(), contents());
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("skeleton.toml"), std::string::npos) << st.message();
  fs::remove_all(d);
}

TEST_F(BundleTest, MissingAndCorruptFilesAreClearErrors) {
  EXPECT_FALSE(load_bundle(dir_ + "/nope").ok());
  for (const char* f : {"bundle.toml", "denoiser.animw", "text_encoder.pt", "vocab.txt", "mean.npy",
                        "skeleton.toml"}) {
    const std::string tmpdir = dir_ + "_copy";
    fs::remove_all(tmpdir);
    fs::copy(dir_, tmpdir);
    fs::remove(fs::path(tmpdir) / f);
    auto r = load_bundle(tmpdir);
    ASSERT_FALSE(r.ok()) << f;
    EXPECT_NE(r.message().find(f), std::string::npos) << f << ": " << r.message();
    // Truncated / garbage contents.
    std::ofstream(fs::path(tmpdir) / f) << "garbage\x01\x02";
    auto r2 = load_bundle(tmpdir);
    EXPECT_FALSE(r2.ok()) << f;
    fs::remove_all(tmpdir);
  }
  // Wrong format version.
  {
    std::ifstream in(fs::path(dir_) / "bundle.toml");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string s = ss.str();
    s.replace(s.find("format = 1"), 10, "format = 9");
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r = load_bundle(dir_);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("format 9"), std::string::npos) << r.message();
    s.replace(s.find("format = 9"), 10, "format = 1");
    s.replace(s.find("condition_blend = 6"), 19, "condition_blend = -3");
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r3 = load_bundle(dir_);
    ASSERT_FALSE(r3.ok());
    EXPECT_NE(r3.message().find("condition_blend"), std::string::npos) << r3.message();
    // A window wider than the horizon the model was trained with is refused, naming both.
    s.replace(s.find("condition_blend = -3"), 20, "condition_blend = 6");
    const std::string wide =
        "attention_window = " + std::to_string(model_->config().rpe_horizon + 1);
    s.replace(s.find("attention_window = 7"), 20, wide);
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r4 = load_bundle(dir_);
    ASSERT_FALSE(r4.ok());
    EXPECT_NE(r4.message().find("attention_window"), std::string::npos) << r4.message();
    EXPECT_NE(r4.message().find("rpe_horizon"), std::string::npos) << r4.message();
    // A negative guard speed is refused rather than read as "off".
    s.replace(s.find(wide), wide.size(), "attention_window = 7");
    ASSERT_NE(s.find("jump_guard_speed = 11.5"), std::string::npos) << s;
    s.replace(s.find("jump_guard_speed = 11.5"), 23, "jump_guard_speed = -2.0");
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r5 = load_bundle(dir_);
    ASSERT_FALSE(r5.ok());
    EXPECT_NE(r5.message().find("jump_guard_speed"), std::string::npos) << r5.message();
    // Bundles written before the key existed: the guard is off.
    s.replace(s.find("jump_guard_speed = -2.0"), 23, "");
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r6 = load_bundle(dir_);
    ASSERT_TRUE(r6.ok()) << r6.message();
    EXPECT_EQ((*r6)->sampling.jump_guard_speed, 0.0);
    // The deviation limit likewise: negative refused, absent = off.
    ASSERT_NE(s.find("jump_guard_deviation = 0.25"), std::string::npos) << s;
    s.replace(s.find("jump_guard_deviation = 0.25"), 27, "jump_guard_deviation = -0.1");
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r7 = load_bundle(dir_);
    ASSERT_FALSE(r7.ok());
    EXPECT_NE(r7.message().find("jump_guard_deviation"), std::string::npos) << r7.message();
    s.replace(s.find("jump_guard_deviation = -0.1"), 27, "");
    std::ofstream(fs::path(dir_) / "bundle.toml") << s;
    auto r8 = load_bundle(dir_);
    ASSERT_TRUE(r8.ok()) << r8.message();
    EXPECT_EQ((*r8)->sampling.jump_guard_deviation, 0.0);
  }
}

TEST_F(BundleTest, GeneratorComposesSegments) {
  auto b = load_bundle(dir_);
  ASSERT_TRUE(b.ok()) << b.message();
  Generator g(*b);
  auto opt = g.default_options();
  EXPECT_EQ(opt.steps, 4);
  opt.seed = 1;
  auto c = g.compose({{"walk", 20}, {"could you wave with your right hand", 15}}, opt);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->frames, 35);
  EXPECT_EQ(c->segment_starts, (std::vector<int64_t>{0, 20, 35}));
  EXPECT_EQ(c->num_joints, layout_.num_joints);
  EXPECT_EQ(c->joints.size(), static_cast<size_t>(35 * layout_.num_joints * 3));
  for (float v : c->joints) ASSERT_TRUE(std::isfinite(v));
  EXPECT_EQ(c->understood[1].unknown_words, (std::vector<std::string>{"could", "you", "your"}));
  // Same seed -> same output.
  auto c2 = g.compose({{"walk", 20}, {"could you wave with your right hand", 15}}, opt);
  ASSERT_TRUE(c2.ok());
  EXPECT_EQ(c->features_normalised, c2->features_normalised);
  // No action word: rejected with the known actions.
  auto bad = g.compose({{"walk", 20}, {"do a backflip", 15}}, opt);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("segment 2"), std::string::npos);
  EXPECT_NE(bad.message().find("known actions"), std::string::npos) << bad.message();
  EXPECT_FALSE(g.compose({}, opt).ok());
  EXPECT_FALSE(g.compose({{"walk", 1}}, opt).ok());
}

// [sampling] decode: absent = ric (the fixture writes none), written and read back, bad values
// refused, and the generator's joints are the chosen decode of its features.
TEST_F(BundleTest, DecodeKey) {
  auto b = load_bundle(dir_);
  ASSERT_TRUE(b.ok()) << b.message();
  EXPECT_EQ((*b)->sampling.decode.method, skeleton::Decode::kRic);
  std::string text;
  {
    std::ifstream in(fs::path(dir_) / "bundle.toml");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  EXPECT_EQ(text.find("decode"), std::string::npos) << text;
  BundleContents c = contents();
  c.sampling.decode = {skeleton::Decode::kFused, 3.0};
  const std::string dir2 = dir_ + "_fused";
  ASSERT_TRUE(write_bundle(dir2, c).ok());
  auto f = load_bundle(dir2);
  ASSERT_TRUE(f.ok()) << f.message();
  EXPECT_EQ((*f)->sampling.decode.method, skeleton::Decode::kFused);
  EXPECT_EQ((*f)->sampling.decode.velocity_weight, 3.0);
  Generator g(*f);
  auto opt = g.default_options();
  opt.seed = 2;
  auto comp = g.compose({{"walk", 20}}, opt);
  ASSERT_TRUE(comp.ok()) << comp.message();
  auto want = skeleton::decode_positions(layout_, comp->features.data(), comp->frames,
                                         (*f)->sampling.decode);
  ASSERT_TRUE(want.ok());
  EXPECT_EQ(comp->joints, *want);
  // A bad name is an error naming the key and the known values.
  {
    std::ifstream in(fs::path(dir2) / "bundle.toml");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  ASSERT_NE(text.find("decode = 'fused'"), std::string::npos) << text;
  text.replace(text.find("decode = 'fused'"), 16, "decode = 'smooth'");
  std::ofstream(fs::path(dir2) / "bundle.toml") << text;
  auto bad = load_bundle(dir2);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("[sampling] decode"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("ric, fk, fused"), std::string::npos) << bad.message();
  fs::remove_all(dir2);
}

// The fixture's bundle, written again with other random weights (same configuration).
std::string write_variant(const std::string& dir, const Bundle& like, uint64_t seed) {
  torch::manual_seed(seed);
  model::FlowMDM m(like.model->config());
  m->eval();
  text::LearnedTextEncoder enc(like.encoder->vocabulary(), like.encoder->config());
  BundleContents c;
  c.layout_name = like.layout_name;
  c.skeleton = &like.skeleton;
  c.mean = &like.mean;
  c.std = &like.std;
  c.model = &m;
  c.encoder = &enc;
  c.training = {{"steps", std::to_string(seed)}};
  auto st = write_bundle(dir, c);
  return st ? std::string() : st.message();
}

TEST_F(BundleTest, AverageIsTheMeanOfEveryWeight) {
  auto a = load_bundle(dir_);
  ASSERT_TRUE(a.ok()) << a.message();
  const std::string d2 = dir_ + "_b", d3 = dir_ + "_c", out = dir_ + "_avg";
  ASSERT_EQ(write_variant(d2, **a, 7), "");
  ASSERT_EQ(write_variant(d3, **a, 8), "");
  auto st = average_bundles({dir_, d2, d3}, out);
  ASSERT_TRUE(st.is_ok()) << st.message();
  auto b = load_bundle(d2), c = load_bundle(d3), avg = load_bundle(out);
  ASSERT_TRUE(b.ok() && c.ok() && avg.ok()) << avg.message();
  torch::NoGradGuard ng;
  auto check = [](const torch::nn::Module& m0, const torch::nn::Module& m1,
                  const torch::nn::Module& m2, const torch::nn::Module& mean) {
    auto p0 = m0.named_parameters(), p1 = m1.named_parameters(), p2 = m2.named_parameters();
    int differing = 0;
    for (const auto& p : mean.named_parameters()) {
      auto want = (p0[p.key()] + p1[p.key()] + p2[p.key()]) / 3.0;
      EXPECT_TRUE(torch::allclose(p.value(), want, 1e-6, 1e-6)) << p.key();
      if (!torch::equal(p0[p.key()], p1[p.key()])) ++differing;
    }
    return differing;
  };
  // Most tensors differ between the inputs (random init), so the mean is not one of them.
  EXPECT_GT(check(*(*a)->model, *(*b)->model, *(*c)->model, *(*avg)->model), 10);
  EXPECT_GT(check(*(*a)->encoder->net(), *(*b)->encoder->net(), *(*c)->encoder->net(),
                  *(*avg)->encoder->net()),
            2);
  // Sampling defaults and provenance come from the first input.
  EXPECT_EQ((*avg)->sampling.condition_blend, 6);
  EXPECT_EQ((*avg)->training.at("averaged_steps"), "0,7,8");
  EXPECT_EQ((*avg)->training.at("averaged_from"), dir_ + "," + d2 + "," + d3);

  // Inputs that cannot be averaged are refused and named.
  EXPECT_FALSE(average_bundles({dir_}, out + "2").is_ok());
  EXPECT_FALSE(average_bundles({dir_, dir_ + "_missing"}, out + "2").is_ok());
  {
    torch::manual_seed(3);
    auto cfg = (*a)->model->config();
    cfg.ff_size = 32;
    model::FlowMDM other(cfg);
    BundleContents bc;
    bc.layout_name = (*a)->layout_name;
    bc.skeleton = &(*a)->skeleton;
    bc.mean = &(*a)->mean;
    bc.std = &(*a)->std;
    bc.model = &other;
    bc.encoder = (*a)->encoder.get();
    const std::string d4 = dir_ + "_d";
    ASSERT_TRUE(write_bundle(d4, bc).is_ok());
    auto bad = average_bundles({dir_, d4}, out + "2");
    ASSERT_FALSE(bad.is_ok());
    EXPECT_NE(bad.message().find(d4 + ": model configuration differs"), std::string::npos)
        << bad.message();
    fs::remove_all(d4);
  }
  EXPECT_FALSE(fs::exists(out + "2"));
  for (const auto& d : {d2, d3, out}) fs::remove_all(d);
}

TEST(SegmentArg, Parses) {
  auto a = parse_segment_arg("walk:4", 30);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->text, "walk");
  EXPECT_EQ(a->frames, 120);
  auto b = parse_segment_arg("wave right hand:2.5", 30);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->frames, 75);
  EXPECT_EQ(parse_segment_arg("note: walk:1", 30)->text, "note: walk");
  for (const char* bad :
       {"walk", "walk:", ":3", "walk:x", "walk:-1", "walk:0", "walk:1e9", "walk:nan", "walk:0.01"})
    EXPECT_FALSE(parse_segment_arg(bad, 30).ok()) << bad;
}

}  // namespace
}  // namespace anim::generate
