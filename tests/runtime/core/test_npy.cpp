#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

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

// A small array stays in the stream buffer until close: a full disk (/dev/full fails every
// write with ENOSPC) must still be reported.
TEST(Npy, WriteReportsAFullDisk) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::vector<float> v(16, 1.0f);
  auto st = npy::write("/dev/full", {16}, v);
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("/dev/full"), std::string::npos) << st.message();
}

TEST(Npy, ReadsSharedHumanML3DSample) {
  auto a = npy::read(std::string(ANIM_SHARED_DIR) + "/data/humanml3d-sample/new_joints_012314.npy");
  ASSERT_TRUE(a.ok()) << a.message();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{170, 22, 3}));
  EXPECT_EQ(a->dtype, npy::DType::kFloat32);
}

TEST(Npy, ReadsFloat64DiffusionArrays) {
  auto a =
      npy::read(std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference/diffusion/betas.npy");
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

// Headers found by fuzz_npy: a shape that is not a tuple used to throw out of parse(), and
// dimensions whose product overflows int64 used to pass the size check.
TEST(Npy, RejectsBadShapesWithoutThrowing) {
  auto make = [](const std::string& shape) {
    std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
    std::string c = "\x93NUMPY\x01";
    c += '\0';
    c += static_cast<char>(dict.size());
    c += '\0';
    return c + dict + std::string(16, '\0');
  };
  for (const char* shape : {"4", "(4", "(2, x)", "(1e3,)", "(-1,)",
                            "(4294967296, 4294967296, 4294967296)", "(4611686018427387904, 2)"}) {
    auto r = npy::parse("bad.npy", make(shape));
    EXPECT_FALSE(r.ok()) << shape;
    EXPECT_NE(r.message().find("bad.npy"), std::string::npos) << r.message();
  }
  auto ok = npy::parse("ok.npy", make("(2, 2)"));
  ASSERT_TRUE(ok.ok()) << ok.message();
  EXPECT_EQ(ok->numel(), 4);
}

TEST(Npy, ToInt64SaturatesFloats) {
  npy::Array a;
  a.dtype = npy::DType::kFloat64;
  a.shape = {4};
  const double v[4] = {1e300, -1e300, std::nan(""), -2.7};
  a.bytes.resize(sizeof v);
  std::memcpy(a.bytes.data(), v, sizeof v);
  const auto i = a.to_int64();
  EXPECT_EQ(i, (std::vector<int64_t>{std::numeric_limits<int64_t>::max(),
                                     std::numeric_limits<int64_t>::min(), 0, -2}));
}
