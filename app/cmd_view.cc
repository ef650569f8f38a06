// `anyrig view`: a self-contained HTML page (three.js inlined) that plays BVH files.
//   anyrig view IN.bvh [IN2.bvh ...] -o page.html [--frames a:b] [--fps N] [--title TEXT]
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app/command.h"
#include "app/cli_args.h"
#include "render/renderer.h"
#include "render/viewer.h"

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
    auto fps = render::ParseFps(parsed->Get("--fps"));
    if (!fps.ok()) return usage_error(fps.status());
    options.max_fps = *fps;
  }
  if (parsed->Has("--up")) {
    auto up = render::ParseUpAxis(parsed->Get("--up"));
    if (!up.ok()) return usage_error(up.status());
    options.up = *up;
  }
  options.title = parsed->Get("--title");
  options.three_js = parsed->Get("--three");
  if (parsed->GetAll("--label").size() > parsed->positional.size()) {
    return usage_error(Status::Error("more --label options than files"));
  }
  auto clips = render::LoadClips(parsed->positional, parsed->GetAll("--label"));
  if (!clips.ok()) {
    std::cerr << "anyrig view: " << clips.status().message() << "\n";
    return 1;
  }
  Status written = render::WriteViewerPage(*clips, options, output);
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
