// The program loads LibTorch only for the subcommands that need it (app/torch_module.h).
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/app/run_anyrig.h"

namespace anyrig {
namespace {

using testing_support::RunAnyrig;

class TorchModuleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char templ[] = "/tmp/anyrig_torch_module_XXXXXX";
    ASSERT_NE(mkdtemp(templ), nullptr);
    dir_ = templ;
    if (RunAnyrig("--help", dir_).out.find("\n  text ") == std::string::npos) {
      GTEST_SKIP() << "anyrig built without LibTorch: no module";
    }
  }
  void TearDown() override { std::system(("rm -rf '" + dir_ + "'").c_str()); }
  std::string dir_;
};

TEST_F(TorchModuleTest, TheProgramItselfDoesNotLinkLibTorch) {
  const std::string listing = dir_ + "/ldd.txt";
  ASSERT_EQ(std::system(("ldd '" + std::string(ANYRIG_BINARY) + "' > '" + listing + "'").c_str()), 0);
  const std::string libs = testing_support::Slurp(listing);
  EXPECT_NE(libs.find("libc.so"), std::string::npos) << libs;  // the listing is real
  EXPECT_EQ(libs.find("libtorch"), std::string::npos) << libs;
}

TEST_F(TorchModuleTest, ABrokenModuleIsAClearErrorNotACrash) {
  const std::string fake = dir_ + "/anyrig_torch.so";
  std::ofstream(fake) << "not a shared object";
  const std::string cmd = "ANYRIG_TORCH_MODULE='" + fake + "' '" + std::string(ANYRIG_BINARY) +
                          "' text similar a b > '" + dir_ + "/out' 2> '" + dir_ + "/err'";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = testing_support::Slurp(dir_ + "/err");
  EXPECT_NE(err.find(fake + ": cannot load the LibTorch module"), std::string::npos) << err;
}

}  // namespace
}  // namespace anyrig
