#include "render/output_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace anyrig::render {
namespace {

TEST(OutputFileTest, WritesWholeFileAndReplaces) {
  const std::string dir = ::testing::TempDir() + "/output_file_test";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/x.txt";
  ASSERT_TRUE(WriteFileAtomically(path, "first").ok());
  ASSERT_TRUE(WriteFileAtomically(path, "second").ok());
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), "second");
  EXPECT_FALSE(std::filesystem::exists(TemporaryPathFor(path)));
}

TEST(OutputFileTest, MissingFolderIsAnErrorNamingThePath) {
  Status s = WriteFileAtomically("/nonexistent-dir/x.txt", "data");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent-dir/x.txt"), std::string::npos);
}

}  // namespace
}  // namespace anyrig::render
