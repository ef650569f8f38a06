#include "render/viewer.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "render/png.h"

namespace anyrig::render {
namespace {

namespace fs = std::filesystem;

RenderClip ExampleClip(const std::string& name) {
  auto clips = LoadClips({std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + name + ".bvh"}, {name});
  EXPECT_TRUE(clips.ok()) << clips.status().message();
  RenderClip clip = clips.ok() ? std::move(clips->front()) : RenderClip{};
  clip.caption = "walks </script> & <b>";
  return clip;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(ViewerTest, ClipJsonHoldsSampledPositions) {
  const RenderClip clip = ExampleClip("fox_walk");  // 26 frames at 24 fps
  ViewerOptions options;
  options.max_fps = 12;
  auto json = ViewerClipJson(clip, options);
  ASSERT_TRUE(json.ok()) << json.status().message();
  EXPECT_NE(json->find("\"frames\":13"), std::string::npos);
  EXPECT_NE(json->find("\"joints\":39"), std::string::npos);
  EXPECT_EQ(json->find("</script>"), std::string::npos);  // escaped as <\/script>
  // 13 frames x (39 joints + 8 End Sites) x 3 numbers.
  const size_t start = json->find("\"positions\":[");
  ASSERT_NE(start, std::string::npos);
  const std::string numbers = json->substr(start);
  EXPECT_EQ(std::count(numbers.begin(), numbers.end(), ','), 13 * 47 * 3 - 1);
}

TEST(ViewerTest, MissingBundleIsAClearError) {
  ViewerOptions options;
  options.three_js = "/nonexistent/three.js";
  auto page = BuildViewerPage({ExampleClip("snake_walk")}, options);
  ASSERT_FALSE(page.ok());
  EXPECT_NE(page.status().message().find("prepare-viewer"), std::string::npos);
}

// ---- The page in a real browser (headless Chromium).

std::string Chromium() {
  const char* env = std::getenv("ANYRIG_CHROMIUM");
  if (env && *env) return env;
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (fs::exists(candidate)) return candidate;
  }
  return "";
}

// Runs the browser on `page`; returns its exit code. `mode` is "--dump-dom" or "--screenshot=..".
// `hash` "#still" draws the first frame only and counts its skeleton pixels (see viewer.cc).
int RunBrowser(const std::string& page, const std::string& hash, const std::string& mode,
               const std::string& out, const std::string& profile) {
  fs::remove_all(profile);
  const std::string command =
      "timeout 45 " + Chromium() +
      " --headless --no-sandbox --disable-gpu --enable-unsafe-swiftshader --disable-quic "
      "--disable-dev-shm-usage"
      " --no-first-run --disable-background-networking --disable-component-update --disable-sync"
      " --hide-scrollbars --window-size=800,500 --user-data-dir=" +
      profile + " " + mode + " file://" + fs::absolute(page).string() + hash + " > " + out +
      " 2>/dev/null";
  return std::system(command.c_str());
}

struct PageResult {
  std::string title;
  int drawn_pixels = -1;    // counted by the page in its WebGL drawing buffer
  int skeleton_pixels = 0;  // counted here in the browser's screenshot
};

// The page's DOM after its scripts ran.
std::string PageDom(const std::string& page, const std::string& dir) {
  const std::string dom = dir + "/dom.html";
  EXPECT_EQ(RunBrowser(page, "#still", "--dump-dom", dom, dir + "/profile1"), 0);
  return ReadAll(dom);
}

// Text between `open` and the next `close`, or "".
std::string Between(const std::string& text, const std::string& open, const std::string& close) {
  const size_t a = text.find(open);
  if (a == std::string::npos) return "";
  const size_t b = text.find(close, a + open.size());
  return b == std::string::npos ? "" : text.substr(a + open.size(), b - a - open.size());
}

// Skeleton-coloured pixels of a screenshot, away from the title (top) and controls (bottom).
int ScreenshotSkeletonPixels(const std::string& page, const std::string& dir, int budget_ms) {
  const std::string shot = dir + "/shot.png";
  fs::remove(shot);
  // The playing page (a still page can reach the capture before its WebGL layer does).
  EXPECT_EQ(
      RunBrowser(page, "",
                 "--virtual-time-budget=" + std::to_string(budget_ms) + " --screenshot=" + shot,
                 "/dev/null", dir + "/profile2"),
      0);
  auto image = ReadPngFile(shot);
  EXPECT_TRUE(image.ok()) << image.status().message();
  if (!image.ok()) return 0;
  int count = 0;
  for (int y = 90; y < image->height - 60; ++y) {
    for (int x = 0; x < image->width; ++x) {
      const Rgb c = image->At(x, y);
      count += (c.b > 150 && c.r < 120) || (c.r > 150 && c.b < 120);
    }
  }
  return count;
}

PageResult OpenInBrowser(const std::string& page, const std::string& dir) {
  PageResult result;
  const std::string dom = PageDom(page, dir);
  result.title = Between(dom, "<title>", "</title>");
  const std::string drawn = Between(dom, "data-skeleton-pixels=\"", "\"");
  if (!drawn.empty()) result.drawn_pixels = std::stoi(drawn);
  result.skeleton_pixels = ScreenshotSkeletonPixels(page, dir, 1500);
  return result;
}

bool BrowserAvailable() {
  if (!Chromium().empty() && fs::exists(DefaultThreeBundlePath())) return true;
  // CI installs both (scripts/apt-packages.txt, scripts/prepare-viewer.sh): there it must run.
  const char* ci = std::getenv("CI");
  if (ci && std::string(ci) == "true") {
    ADD_FAILURE() << "CI: chromium or " << DefaultThreeBundlePath() << " is missing";
  }
  return false;
}

TEST(ViewerTest, PagePlaysInHeadlessChromium) {
  if (!BrowserAvailable()) GTEST_SKIP() << "no chromium or three.js bundle here";
  const std::string dir = ::testing::TempDir() + "/viewer_test_ok";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string page = dir + "/page.html";
  ASSERT_TRUE(
      WriteViewerPage({ExampleClip("human_bandai_walk"), ExampleClip("spider_walk")}, {}, page)
          .ok());
  const PageResult result = OpenInBrowser(page, dir);
  EXPECT_EQ(result.title, "anyrig view: ok");
  EXPECT_GT(result.drawn_pixels, 300);
  EXPECT_GT(result.skeleton_pixels, 300);
}

TEST(ViewerTest, BrokenScriptIsReportedByThePage) {
  if (!BrowserAvailable()) GTEST_SKIP() << "no chromium or three.js bundle here";
  const std::string dir = ::testing::TempDir() + "/viewer_test_broken";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir + "/bad.js") << "throw new Error('bundle exploded');\n";
  ViewerOptions options;
  options.three_js = dir + "/bad.js";
  const std::string page = dir + "/page.html";
  ASSERT_TRUE(WriteViewerPage({ExampleClip("fox_walk")}, options, page).ok());
  const std::string title = Between(PageDom(page, dir), "<title>", "</title>");
  EXPECT_EQ(title.rfind("anyrig view: error", 0), 0u) << title;
  EXPECT_NE(title.find("bundle exploded"), std::string::npos) << title;
}

}  // namespace
}  // namespace anyrig::render
