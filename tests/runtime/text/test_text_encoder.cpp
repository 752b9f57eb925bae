#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "runtime/text/learned_encoder.hpp"
#include "tests/runtime/text/test_vocab_fixture.hpp"

namespace anim::text {
namespace {

LearnedEncoderConfig tiny() {
  LearnedEncoderConfig c;
  c.embed_dim = 32;
  c.hidden_dim = 64;
  c.out_dim = 16;
  c.layers = 1;
  return c;
}

TEST(LearnedEncoder, ShapesAndDeterminism) {
  torch::manual_seed(1);
  LearnedTextEncoder enc(testing::small_vocabulary(), tiny());
  enc.set_training(false);
  auto e = enc.encode({"walk", "a person waves their right hand", "", "xyzzy"});
  ASSERT_EQ(e.sizes(), (std::vector<int64_t>{4, 16}));
  EXPECT_TRUE(torch::isfinite(e).all().item<bool>());
  auto e2 = enc.encode({"walk"});
  EXPECT_TRUE(torch::allclose(e[0], e2[0], 1e-5, 1e-6));
  // Inflections give the very same vector.
  auto a = enc.encode({"waving their right hands", "waves their right hand"});
  EXPECT_TRUE(torch::allclose(a[0], a[1]));
  EXPECT_EQ(enc.encode({}).size(0), 0);
}

TEST(LearnedEncoder, SaveLoadRoundTripAndBadFile) {
  torch::manual_seed(2);
  LearnedTextEncoder enc(testing::small_vocabulary(), tiny());
  enc.set_training(false);
  const auto dir = std::filesystem::temp_directory_path() / "anim_text_enc_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "enc.pt").string();
  ASSERT_TRUE(enc.save_weights(path).is_ok());
  torch::manual_seed(3);
  LearnedTextEncoder other(testing::small_vocabulary(), tiny());
  other.set_training(false);
  EXPECT_FALSE(torch::allclose(enc.encode({"bow"}), other.encode({"bow"})));
  ASSERT_TRUE(other.load_weights(path).is_ok());
  EXPECT_TRUE(torch::allclose(enc.encode({"bow"}), other.encode({"bow"})));
  auto cfg = tiny();
  cfg.out_dim = 8;
  LearnedTextEncoder wrong(testing::small_vocabulary(), cfg);
  EXPECT_FALSE(wrong.load_weights(path).is_ok());
  EXPECT_FALSE(other.load_weights((dir / "missing.pt").string()).is_ok());
  std::filesystem::remove_all(dir);
}

// The encoder learns to tell actions apart from template phrases; paraphrases that appear in
// no template must land on the right action (nearest class centroid).
TEST(LearnedEncoder, LearnsActionsAndGeneralisesToParaphrases) {
  torch::manual_seed(4);
  LearnedTextEncoder enc(testing::small_vocabulary(), tiny());
  const std::vector<std::pair<std::string, int>> train = {
      {"walk", 0},
      {"a person walks forward", 0},
      {"walking forward", 0},
      {"walk happily", 0},
      {"wave right hand", 1},
      {"a person waves their right hand", 1},
      {"waving their right hand", 1},
      {"wave left hand", 2},
      {"a person waves their left hand", 2},
      {"bow", 3},
      {"a person bows", 3},
      {"run", 4},
      {"a person runs forward", 4},
  };
  auto head = torch::nn::Linear(16, 5);
  std::vector<torch::Tensor> params = enc.trainable_parameters();
  for (auto& p : head->parameters()) params.push_back(p);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(1e-2));
  std::vector<std::string> texts;
  std::vector<int64_t> labels;
  for (const auto& [t, l] : train) {
    texts.push_back(t);
    labels.push_back(l);
  }
  auto target = torch::tensor(labels);
  enc.set_training(true);
  double first = 0, last = 0;
  for (int it = 0; it < 150; ++it) {
    auto loss = torch::nn::functional::cross_entropy(head(enc.encode(texts)), target);
    opt.zero_grad();
    loss.backward();
    opt.step();
    if (it == 0) first = loss.item<double>();
    last = loss.item<double>();
  }
  EXPECT_LT(last, 0.2 * first);
  enc.set_training(false);
  torch::NoGradGuard ng;
  auto predict = [&](const std::string& t) {
    return head(enc.encode({t})).argmax(1).item<int64_t>();
  };
  EXPECT_EQ(predict("could you wave with your right hand"), 1);
  EXPECT_EQ(predict("please wave your left hand now"), 2);
  EXPECT_EQ(predict("walking forward quickly"), 0);
  EXPECT_EQ(predict("an old man strolls"), 0);
  EXPECT_EQ(predict("bowing politely"), 3);
}

}  // namespace
}  // namespace anim::text
