#include <gtest/gtest.h>

#include <sstream>

#include "runtime/app/motion/command_registry.hpp"

namespace {

// Runs f with std::cerr captured; returns what it printed and the exit code it threw.
template <class F>
std::pair<std::string, int> capture(F f) {
  std::ostringstream err;
  auto* old = std::cerr.rdbuf(err.rdbuf());
  int code = -1;
  try {
    f();
  } catch (const anim::cli::ExitCode& e) {
    code = e.code;
  }
  std::cerr.rdbuf(old);
  return {err.str(), code};
}

constexpr anim::cli::Fail fail_sub{"motion bvh"};
constexpr anim::cli::Fail fail_cmd{"motion generate"};

}  // namespace

TEST(CliFail, SubcommandForm) {
  auto [out, code] = capture([] { fail_sub("info", std::string("cannot open 'x.bvh'")); });
  EXPECT_EQ(out, "motion bvh info: cannot open 'x.bvh'\n");
  EXPECT_EQ(code, 1);
}

TEST(CliFail, CommandFormWithCode) {
  auto [out, code] = capture([] { fail_cmd("--pe must be bpe, ape or rpe", 2); });
  EXPECT_EQ(out, "motion generate: --pe must be bpe, ape or rpe\n");
  EXPECT_EQ(code, 2);
  auto [out1, code1] = capture([] { fail_cmd(std::string("bad")); });
  EXPECT_EQ(out1, "motion generate: bad\n");
  EXPECT_EQ(code1, 1);
}
