#include "skeleton/file_io.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

namespace anyrig {
namespace {

class FileIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char templ[] = "/tmp/anyrig_file_io_XXXXXX";
    ASSERT_NE(mkdtemp(templ), nullptr);
    dir_ = templ;
  }
  void TearDown() override { std::system(("rm -rf '" + dir_ + "'").c_str()); }
  int EntriesInDir() const {
    int n = 0;
    DIR* d = opendir(dir_.c_str());
    while (dirent* e = readdir(d)) n += std::string(e->d_name) != "." && std::string(e->d_name) != "..";
    closedir(d);
    return n;
  }
  std::string dir_;
};

TEST_F(FileIoTest, WritesWholeFilesAndReplacesOldOnes) {
  const std::string path = dir_ + "/out.txt";
  ASSERT_TRUE(WriteFileAtomically(path, "first").ok());
  ASSERT_TRUE(WriteFileAtomically(path, std::string("second\0binary", 13)).ok());
  auto text = ReadWholeFile(path);
  ASSERT_TRUE(text.ok()) << text.status().message();
  EXPECT_EQ(*text, std::string("second\0binary", 13));
  EXPECT_EQ(EntriesInDir(), 1);  // no temporary file left behind
  struct stat st;
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
}

TEST_F(FileIoTest, FailuresNameThePathAndLeaveNothing) {
  const Status missing_dir = WriteFileAtomically(dir_ + "/no/such/folder/x.txt", "data");
  ASSERT_FALSE(missing_dir.ok());
  EXPECT_NE(missing_dir.message().find(dir_ + "/no/such/folder/x.txt"), std::string::npos);
  // A folder where the file should go: the rename fails and the temporary file is removed.
  ASSERT_EQ(::mkdir((dir_ + "/taken").c_str(), 0755), 0);
  ASSERT_EQ(::mkdir((dir_ + "/taken/inner").c_str(), 0755), 0);
  EXPECT_FALSE(WriteFileAtomically(dir_ + "/taken", "data").ok());
  EXPECT_EQ(EntriesInDir(), 1);
  auto unreadable = ReadWholeFile(dir_ + "/none.txt");
  ASSERT_FALSE(unreadable.ok());
  EXPECT_NE(unreadable.status().message().find(dir_ + "/none.txt: cannot open"), std::string::npos);
}

}  // namespace
}  // namespace anyrig
