#include "render/video.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>

namespace anyrig::render {
namespace {

namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/video_test_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

int FilesIn(const std::string& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

Status EncodeFrames(const std::string& path, int frames) {
  auto encoder = VideoEncoder::Open(path, 64, 48, 10.0);
  if (!encoder.ok()) return encoder.status();
  Image frame(64, 48, Rgb{240, 240, 240});
  for (int k = 0; k < frames; ++k) {
    FillRect(frame, k * 4, 10, k * 4 + 8, 30, Rgb{200, 30, 30});
    Status s = (*encoder)->AddFrame(frame);
    if (!s.ok()) return s;
  }
  return (*encoder)->Finish();
}

TEST(VideoTest, FormatFromExtension) {
  EXPECT_EQ(*VideoFormatForPath("a/b.MP4"), VideoFormat::kMp4);
  EXPECT_EQ(*VideoFormatForPath("x.gif"), VideoFormat::kGif);
  EXPECT_FALSE(VideoFormatForPath("x.avi").ok());
  EXPECT_FALSE(VideoFormatForPath("dir.mp4/file").ok());
}

TEST(VideoTest, EncodesMp4AndGif) {
  unsetenv("ANYRIG_FFMPEG");
  const std::string dir = FreshDir("encode");
  ASSERT_TRUE(EncodeFrames(dir + "/a.mp4", 8).ok());
  ASSERT_TRUE(EncodeFrames(dir + "/a.gif", 8).ok());
  std::ifstream mp4(dir + "/a.mp4", std::ios::binary);
  std::string head(12, '\0');
  mp4.read(&head[0], 12);
  EXPECT_EQ(head.substr(4, 4), "ftyp");
  std::ifstream gif(dir + "/a.gif", std::ios::binary);
  std::string magic(6, '\0');
  gif.read(&magic[0], 6);
  EXPECT_EQ(magic, "GIF89a");
  EXPECT_EQ(FilesIn(dir), 2);  // no temporaries or logs left
}

TEST(VideoTest, OddSizeForMp4IsAnError) {
  EXPECT_FALSE(VideoEncoder::Open(FreshDir("odd") + "/a.mp4", 63, 48, 10).ok());
}

TEST(VideoTest, MissingFfmpegIsAClearErrorAndNoFile) {
  const std::string dir = FreshDir("missing");
  setenv("ANYRIG_FFMPEG", "/nonexistent/ffmpeg", 1);
  auto encoder = VideoEncoder::Open(dir + "/a.mp4", 64, 48, 10);
  unsetenv("ANYRIG_FFMPEG");
  ASSERT_FALSE(encoder.ok());
  EXPECT_NE(encoder.status().message().find("ffmpeg"), std::string::npos);
  EXPECT_EQ(FilesIn(dir), 0);
}

TEST(VideoTest, FailingEncoderLeavesNoFile) {
  const std::string dir = FreshDir("failing");
  setenv("ANYRIG_FFMPEG", "false", 1);  // runs, reads nothing, exits 1
  Status s = EncodeFrames(dir + "/a.mp4", 200);
  unsetenv("ANYRIG_FFMPEG");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(FilesIn(dir), 0);
}

TEST(VideoTest, AbandonedEncoderLeavesNoFile) {
  const std::string dir = FreshDir("abandoned");
  {
    auto encoder = VideoEncoder::Open(dir + "/a.mp4", 64, 48, 10);
    ASSERT_TRUE(encoder.ok());
    ASSERT_TRUE((*encoder)->AddFrame(Image(64, 48, Rgb{})).ok());
    EXPECT_FALSE((*encoder)->AddFrame(Image(32, 48, Rgb{})).ok());  // wrong size
  }
  EXPECT_EQ(FilesIn(dir), 0);
}

}  // namespace
}  // namespace anyrig::render
