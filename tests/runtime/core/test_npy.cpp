#include <gtest/gtest.h>

#include <filesystem>

#include "runtime/core/npy.hpp"

using namespace anim;

TEST(Npy, RoundTripFloat32) {
  auto path = (std::filesystem::temp_directory_path() / "anim_test_npy.npy").string();
  std::vector<float> v = {1.f, 2.5f, -3.f, 4.f, 5.f, 6.f};
  ASSERT_TRUE(npy::write(path, {2, 3}, v).is_ok());
  auto a = npy::read(path);
  ASSERT_TRUE(a.ok()) << a.message();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a->to_float(), v);
}

TEST(Npy, ReadsSharedHumanML3DSample) {
  auto a = npy::read(std::string(ANIM_SHARED_DIR) + "/data/humanml3d-sample/new_joints_012314.npy");
  ASSERT_TRUE(a.ok()) << a.message();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{170, 22, 3}));
  EXPECT_EQ(a->dtype, npy::DType::kFloat32);
}

TEST(Npy, ReadsFloat64DiffusionArrays) {
  auto a = npy::read(std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference/diffusion/betas.npy");
  ASSERT_TRUE(a.ok()) << a.message();
  EXPECT_EQ(a->dtype, npy::DType::kFloat64);
  EXPECT_EQ(a->numel(), 1000);
  EXPECT_NEAR(a->at(0), 4.12842e-05, 1e-9);
}

TEST(Npy, RejectsGarbageAndTruncation) {
  EXPECT_FALSE(npy::parse("x", "").ok());
  EXPECT_FALSE(npy::parse("x", "hello world, not npy").ok());
  std::string hdr = "\x93NUMPY\x01";
  hdr += '\0';
  std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (100, 3), }";
  hdr += static_cast<char>(dict.size());
  hdr += '\0';
  hdr += dict;
  hdr += std::string(12, '\0');  // far less than 1200 bytes
  auto r = npy::parse("trunc.npy", hdr);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("truncated"), std::string::npos);
}
