// Runs the real `anyrig text` subcommand: JSON output, ids, --file, -o, similar, errors.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "tests/app/run_anyrig.h"

namespace anyrig {
namespace {

using testing_support::RunResult;
using testing_support::Slurp;

class CmdTextTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char templ[] = "/tmp/anyrig_cmd_text_XXXXXX";
    ASSERT_NE(mkdtemp(templ), nullptr);
    dir_ = templ;
    static const bool has_text = Run("--help").out.find("\n  text ") != std::string::npos;
    if (!has_text) {
      GTEST_SKIP() << "anyrig built without LibTorch: no text subcommand";
    }
  }
  void TearDown() override { std::system(("rm -rf '" + dir_ + "'").c_str()); }

  // Runs `anyrig ARGS` (ARGS already shell-quoted).
  RunResult Run(const std::string& args) { return testing_support::RunAnyrig(args, dir_); }

  std::string dir_;
};

int CountLines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

TEST_F(CmdTextTest, EmbedPrintsOneJsonArrayPerSentence) {
  const RunResult r = Run("text embed 'a dog runs' 'a cat sleeps'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(CountLines(r.out), 2);
  const std::string first = r.out.substr(0, r.out.find('\n'));
  EXPECT_EQ(first.front(), '[');
  EXPECT_EQ(first.back(), ']');
  int commas = 0;
  for (char c : first) commas += c == ',';
  EXPECT_EQ(commas, 511);
}

TEST_F(CmdTextTest, IdsFileAndHdf5Output) {
  { std::ofstream(dir_ + "/in.txt") << "a dog runs\n:\n"; }
  const RunResult ids = Run("text embed --ids --file '" + dir_ + "/in.txt' 'héllo'");
  ASSERT_EQ(ids.exit_code, 0) << ids.err;
  // Arguments first, then the file's lines; the same ids as the JavaScript tokenizer.
  EXPECT_EQ(ids.out, "[1786,1133,120,102]\n[11,959,2696]\n[30,57]\n");
  const RunResult h5 = Run("text embed -o '" + dir_ + "/e.h5' --file '" + dir_ + "/in.txt'");
  ASSERT_EQ(h5.exit_code, 0) << h5.err;
  // anyrig's integrity header in the 512-byte user block, then the HDF5 signature
  const std::string bytes = Slurp(dir_ + "/e.h5");
  EXPECT_EQ(bytes.substr(0, 12), "anyrig-h5 1\n");
  EXPECT_EQ(bytes.substr(513, 3), "HDF");
}

TEST_F(CmdTextTest, SimilarPrintsTheCosine) {
  const RunResult same = Run("text similar --threads 2 'a dog runs' 'a dog runs'");
  ASSERT_EQ(same.exit_code, 0) << same.err;
  EXPECT_EQ(same.out, "1.000000\n");
}

TEST_F(CmdTextTest, UserErrors) {
  EXPECT_EQ(Run("text similar 'only one'").exit_code, 2);
  EXPECT_EQ(Run("text embed --threads zero x").exit_code, 2);
  const RunResult missing = Run("text embed --weights '" + dir_ + "/none.h5' x");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find(dir_ + "/none.h5"), std::string::npos) << missing.err;
  EXPECT_FALSE(std::ifstream(dir_ + "/none.h5").good());
}

}  // namespace
}  // namespace anyrig
