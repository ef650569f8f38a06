#include "render/manifest_caption.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace anyrig::render {
namespace {

TEST(ManifestCaptionTest, FindsTheFirstCaptionOfTheFile) {
  const std::string manifest =
      "{\"file\": \"a/x.bvh\", \"captions\": [\"a person walks\", \"someone walks\"]}\n"
      "{\"file\": \"a/y.bvh\", \"captions\": [\"a fox \\\"trots\\\"\\u00e9\"], \"split\": "
      "\"test\"}\n"
      "{\"note\": \"a/z.bvh\", \"captions\": [\"wrong key\"]}\n";
  EXPECT_EQ(CaptionFromManifest(manifest, "a/x.bvh"), "a person walks");
  EXPECT_EQ(CaptionFromManifest(manifest, "a/y.bvh"), "a fox \"trots\"?");
  EXPECT_EQ(CaptionFromManifest(manifest, "a/z.bvh"), "");
  EXPECT_EQ(CaptionFromManifest(manifest, "x.bvh"), "");  // whole paths only
  EXPECT_EQ(CaptionFromManifest("{\"file\": \"a/x.bvh\", \"captions\": [\"unterminated", "a/x.bvh"),
            "");
}

TEST(ManifestCaptionTest, SharedDataClipsHaveCaptions) {
  const std::string data = std::string(ANYRIG_SHARED_DIR) + "/data";
  const std::string clip = data + "/bandai/ds1/dataset-1_bow_active_001.bvh";
  if (!std::filesystem::exists(clip)) GTEST_SKIP() << "no shared data at " << data;
  EXPECT_EQ(FindManifestCaption(clip), "an energetic person bows");
  EXPECT_EQ(FindManifestCaption(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/fox_walk.bvh"),
            "");
}

}  // namespace
}  // namespace anyrig::render
