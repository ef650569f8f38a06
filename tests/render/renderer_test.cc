#include "render/renderer.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>

#include "render/png.h"

namespace anyrig::render {
namespace {

namespace fs = std::filesystem;

RenderClip ExampleClip(const std::string& name) {
  auto clips = LoadClips({std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + name + ".bvh"}, {name});
  EXPECT_TRUE(clips.ok()) << clips.status().message();
  RenderClip clip = clips.ok() ? std::move(clips->front()) : RenderClip{};
  clip.caption = "a test caption";
  return clip;
}

// Bounding box of strongly coloured pixels (the bones: blue, orange-red or near-black); the
// clips under test have no caption, so no title text is counted.
struct Ink {
  int count = 0, x_lo = 1 << 30, x_hi = -1, y_lo = 1 << 30, y_hi = -1;
};
Ink FindBones(const Image& image, int x0, int x1, int y0, int y1) {
  Ink ink;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const Rgb c = image.At(x, y);
      const bool blue = c.b > 150 && c.r < 120;
      const bool red = c.r > 150 && c.b < 120;
      const bool dark = c.r < 90 && c.g < 90 && c.b < 90;  // centre bones; text is grey (100)
      if (!blue && !red && !dark) continue;
      ++ink.count;
      ink.x_lo = std::min(ink.x_lo, x), ink.x_hi = std::max(ink.x_hi, x);
      ink.y_lo = std::min(ink.y_lo, y), ink.y_hi = std::max(ink.y_hi, y);
    }
  }
  return ink;
}

TEST(RendererTest, ParsesOptions) {
  int w = 0, h = 0, a = -5, b = -5;
  EXPECT_TRUE(ParseSize("640x360", &w, &h).ok());
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 360);
  EXPECT_FALSE(ParseSize("640", &w, &h).ok());
  EXPECT_FALSE(ParseSize("8x8", &w, &h).ok());
  EXPECT_FALSE(ParseSize("640x360x", &w, &h).ok());
  EXPECT_TRUE(ParseFrameRange("10:20", &a, &b).ok());
  EXPECT_EQ(a, 10);
  EXPECT_EQ(b, 20);
  EXPECT_TRUE(ParseFrameRange("5:", &a, &b).ok());
  EXPECT_EQ(b, -1);
  EXPECT_TRUE(ParseFrameRange(":7", &a, &b).ok());
  EXPECT_EQ(a, 0);
  EXPECT_FALSE(ParseFrameRange("7:7", &a, &b).ok());
  EXPECT_FALSE(ParseFrameRange("x:7", &a, &b).ok());
  EXPECT_FALSE(ParseFrameRange("7", &a, &b).ok());
  EXPECT_EQ(*ParseView("side"), View::kSide);
  EXPECT_FALSE(ParseView("diagonal").ok());
  EXPECT_EQ(*ParseUpAxis("z"), UpAxis::kZ);
  EXPECT_EQ(*ParseUpAxis("auto"), UpAxis::kAuto);
  EXPECT_FALSE(ParseUpAxis("w").ok());
}

// Each rig fills a good part of its panel, centred, whatever its size (cm humans, unit-size
// creatures) and shape (a flat spider, a rearing snake).
TEST(RendererTest, FramesEveryRigCentredAndLarge) {
  for (const char* name :
       {"fox_walk", "spider_walk", "snake_walk", "human_bandai_walk", "human_cmu_walk"}) {
    RenderOptions options;
    options.width = 320;
    options.height = 240;
    for (View view : {View::kAuto, View::kSide, View::kTop}) {
      options.view = view;
      RenderClip clip = ExampleClip(name);
      clip.caption.clear();
      auto image = RenderFrame({clip}, options, 0.3);
      ASSERT_TRUE(image.ok()) << image.status().message();
      EXPECT_EQ(image->width, 320);
      const Ink ink = FindBones(*image, 0, 320, 0, 240);
      ASSERT_GT(ink.count, 150) << name;
      const int w = ink.x_hi - ink.x_lo, h = ink.y_hi - ink.y_lo;
      EXPECT_GT(std::max(w / 320.0, h / 240.0), 0.35) << name << " is tiny";
      const double cx = 0.5 * (ink.x_lo + ink.x_hi), cy = 0.5 * (ink.y_lo + ink.y_hi);
      EXPECT_NEAR(cx, 160, 70) << name;
      EXPECT_NEAR(cy, 125, 75) << name;
    }
  }
}

TEST(RendererTest, PanelsSideBySide) {
  RenderOptions options;
  options.width = 400;
  options.height = 200;
  auto image = RenderFrame({ExampleClip("fox_walk"), ExampleClip("human_cmu_walk")}, options, 0.5);
  ASSERT_TRUE(image.ok());
  EXPECT_GT(FindBones(*image, 0, 200, 0, 200).count, 100);
  EXPECT_GT(FindBones(*image, 200, 400, 0, 200).count, 100);
}

TEST(RendererTest, ContactSheetLayout) {
  RenderOptions options;
  options.sheet_frames = 4;
  auto sheet = RenderContactSheet({ExampleClip("spider_walk"), ExampleClip("trex_walk")}, options);
  ASSERT_TRUE(sheet.ok());
  EXPECT_EQ(sheet->width, 4 * 220);
  EXPECT_GT(sheet->height, 2 * 220);
  for (int col = 0; col < 4; ++col) {
    EXPECT_GT(FindBones(*sheet, col * 220, (col + 1) * 220, 0, sheet->height / 2).count, 50) << col;
    EXPECT_GT(FindBones(*sheet, col * 220, (col + 1) * 220, sheet->height / 2, sheet->height).count,
              50);
  }
}

TEST(RendererTest, RenderToFileAndErrors) {
  const std::string dir = ::testing::TempDir() + "/renderer_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::vector<RenderClip> clips = {ExampleClip("snake_walk")};
  RenderOptions options;
  options.width = 160;
  options.height = 90;
  RenderStats stats;
  ASSERT_TRUE(RenderToFile(clips, options, dir + "/s.gif", &stats).ok());
  EXPECT_EQ(stats.frames, clips[0].motion.num_frames);  // 24 fps source, same fps out
  ASSERT_TRUE(RenderToFile(clips, options, dir + "/s.png").ok());
  EXPECT_TRUE(ReadPngFile(dir + "/s.png").ok());
  EXPECT_FALSE(RenderToFile(clips, options, dir + "/s.avi").ok());
  options.first_frame = 500;  // beyond the clip
  EXPECT_FALSE(RenderToFile(clips, options, dir + "/late.mp4").ok());
  options.first_frame = 0;
  EXPECT_FALSE(RenderToFile({}, options, dir + "/empty.png").ok());
  setenv("ANYRIG_FFMPEG", "/nonexistent/ffmpeg", 1);
  Status missing = RenderToFile(clips, options, dir + "/m.mp4");
  unsetenv("ANYRIG_FFMPEG");
  EXPECT_FALSE(missing.ok());
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 2);  // s.gif, s.png; nothing partial
}

}  // namespace
}  // namespace anyrig::render
