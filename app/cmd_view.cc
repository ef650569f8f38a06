// `anyrig view`: a self-contained HTML page (three.js inlined) that plays BVH files.
//   anyrig view IN.bvh [IN2.bvh ...] -o page.html [--frames a:b] [--fps N] [--title TEXT]
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app/command.h"
#include "app/cli_args.h"
#include "app/render/manifest_caption.h"
#include "app/render/viewer.h"
#include "skeleton/bvh.h"

namespace anyrig::app {
namespace {

using app::OptionSpec;

const std::vector<OptionSpec>& ViewSpecs() {
  static const std::vector<OptionSpec> specs = {
      {"--output", "-o", "PAGE", "output HTML page (required; opens from disk, no server)"},
      {"--frames", "", "A:B", "source frames A..B-1 of each file (default: all)"},
      {"--fps", "", "N", "sample positions at most N times a second (default 30)"},
      {"--up", "", "AXIS",
       "vertical axis: auto (default; found from the legs by skeleton/canonical.h), y or z"},
      {"--title", "", "TEXT", "page title (default: the first file's caption in a data manifest)"},
      {"--label", "", "TEXT", "clip label, once per file in order (default: file name)"},
      {"--three", "", "JS",
       "three.js bundle to inline (default: $ANYRIG_THREE_JS or "
       "third_party/npm/anyrig-three.js from scripts/prepare-viewer.sh)"},
  };
  return specs;
}

void PrintViewHelp(std::ostream& out) {
  out << "usage: anyrig view IN.bvh [IN2.bvh ...] -o PAGE.html [options]\n\n"
         "Writes one HTML page that plays the files side by side in a browser: drag to orbit,\n"
         "wheel to zoom, play/pause (space), timeline, speed. Everything is inside the page.\n\n"
         "options:\n";
  app::PrintOptions(out, ViewSpecs());
}

int RunView(const std::vector<std::string>& args) {
  auto parsed = app::ParseArgs(args, 1, ViewSpecs());
  if (!parsed.ok()) {
    std::cerr << "anyrig view: " << parsed.status().message() << "\n";
    return 2;
  }
  if (parsed->help) {
    PrintViewHelp(std::cout);
    return 0;
  }
  const std::string output = parsed->Get("--output");
  if (parsed->positional.empty() || output.empty()) {
    std::cerr << "anyrig view: expected one or more BVH files and -o PAGE.html\n\n";
    PrintViewHelp(std::cerr);
    return 2;
  }
  auto usage_error = [](const Status& s) {
    std::cerr << "anyrig view: " << s.message() << "\n";
    return 2;
  };
  render::ViewerOptions options;
  if (parsed->Has("--frames")) {
    Status s =
        render::ParseFrameRange(parsed->Get("--frames"), &options.first_frame, &options.end_frame);
    if (!s.ok()) return usage_error(s);
  }
  if (parsed->Has("--fps")) {
    const std::string text = parsed->Get("--fps");
    char* end = nullptr;
    options.max_fps = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !(options.max_fps > 0.0) || options.max_fps > 240.0) {
      return usage_error(Status::Error("--fps: expected a number in (0, 240], got '" + text + "'"));
    }
  }
  if (parsed->Has("--up")) {
    auto up = render::ParseUpAxis(parsed->Get("--up"));
    if (!up.ok()) return usage_error(up.status());
    options.up = *up;
  }
  options.title = parsed->Get("--title");
  options.three_js = parsed->Get("--three");
  const std::vector<std::string> labels = parsed->GetAll("--label");
  if (labels.size() > parsed->positional.size()) {
    return usage_error(Status::Error("more --label options than files"));
  }
  std::vector<render::RenderClip> clips;
  for (size_t i = 0; i < parsed->positional.size(); ++i) {
    const std::string& path = parsed->positional[i];
    auto file = ReadBvhFile(path);
    if (!file.ok()) {
      std::cerr << "anyrig view: " << file.status().message() << "\n";
      return 1;
    }
    render::RenderClip clip;
    clip.label = i < labels.size() ? labels[i] : std::filesystem::path(path).filename().string();
    clip.caption = render::FindManifestCaption(path);
    clip.skeleton = std::move(file->skeleton);
    clip.motion = std::move(file->motion);
    clips.push_back(std::move(clip));
  }
  Status written = render::WriteViewerPage(clips, options, output);
  if (!written.ok()) {
    std::cerr << "anyrig view: " << written.message() << "\n";
    return 1;
  }
  std::cerr << "anyrig view: wrote " << output << " (" << std::filesystem::file_size(output) / 1024
            << " KiB)\n";
  return 0;
}

const CommandRegistration kView{"view", "self-contained HTML page (three.js) that plays BVH files",
                                RunView};

}  // namespace
}  // namespace anyrig::app
