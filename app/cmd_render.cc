// `anyrig render`: stick-figure images and videos of BVH files.
//   anyrig render IN.bvh [IN2.bvh ...] -o out.mp4|out.gif|out.png [--frames a:b] [--fps N]
//                 [--size WxH] [--view auto|front|side|top] [--title TEXT] [--label TEXT]...
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "app/command.h"
#include "app/cli_args.h"
#include "render/renderer.h"

namespace anyrig::app {
namespace {

using app::OptionSpec;

const std::vector<OptionSpec>& RenderSpecs() {
  static const std::vector<OptionSpec> specs = {
      {"--output", "-o", "OUT", "output: .mp4 or .gif video, or .png contact sheet (required)"},
      {"--frames", "", "A:B", "source frames A..B-1 of each file (default: all)"},
      {"--fps", "", "N", "video frames per second (default: the fastest file's, at most 30)"},
      {"--size", "", "WxH", "image size (default: 640x360 video; 220x220 per sheet cell)"},
      {"--view", "", "VIEW",
       "auto (three-quarter, default), front, side or top; relative to "
       "the way each character faces"},
      {"--up", "", "AXIS",
       "vertical axis: auto (default; found from the legs by skeleton/canonical.h), y or z"},
      {"--title", "", "TEXT", "title (default: the first file's caption in a data manifest)"},
      {"--label", "", "TEXT", "panel label, once per file in order (default: file name)"},
      {"--sheet", "", "N", "contact sheet: frames per file, evenly spaced (default 6)"},
  };
  return specs;
}

void PrintRenderHelp(std::ostream& out) {
  out << "usage: anyrig render IN.bvh [IN2.bvh ...] -o OUT.mp4|OUT.gif|OUT.png [options]\n\n"
         "Draws each file as a stick figure (bones, joints, floor grid, shadow, root trail) with "
         "a\n"
         "camera that follows it; several files become side-by-side panels (video) or rows\n"
         "(contact sheet). Video is encoded by ffmpeg ($ANYRIG_FFMPEG to choose another).\n\n"
         "options:\n";
  app::PrintOptions(out, RenderSpecs());
}

int RunRender(const std::vector<std::string>& args) {
  auto parsed = app::ParseArgs(args, 1, RenderSpecs());
  if (!parsed.ok()) {
    std::cerr << "anyrig render: " << parsed.status().message() << "\n";
    return 2;
  }
  if (parsed->help) {
    PrintRenderHelp(std::cout);
    return 0;
  }
  const std::string output = parsed->Get("--output");
  if (parsed->positional.empty() || output.empty()) {
    std::cerr << "anyrig render: expected one or more BVH files and -o OUT\n\n";
    PrintRenderHelp(std::cerr);
    return 2;
  }
  render::RenderOptions options;
  auto usage_error = [](const Status& s) {
    std::cerr << "anyrig render: " << s.message() << "\n";
    return 2;
  };
  if (parsed->Has("--frames")) {
    Status s =
        render::ParseFrameRange(parsed->Get("--frames"), &options.first_frame, &options.end_frame);
    if (!s.ok()) return usage_error(s);
  }
  if (parsed->Has("--size")) {
    Status s = render::ParseSize(parsed->Get("--size"), &options.width, &options.height);
    if (!s.ok()) return usage_error(s);
  }
  if (parsed->Has("--fps")) {
    auto fps = render::ParseFps(parsed->Get("--fps"));
    if (!fps.ok()) return usage_error(fps.status());
    options.fps = *fps;
  }
  if (parsed->Has("--sheet")) {
    const std::string text = parsed->Get("--sheet");
    if (!ParseInteger(text, 1, 64, &options.sheet_frames)) {
      return usage_error(Status::Error("--sheet: expected 1..64, got '" + text + "'"));
    }
  }
  if (parsed->Has("--view")) {
    auto view = render::ParseView(parsed->Get("--view"));
    if (!view.ok()) return usage_error(view.status());
    options.view = *view;
  }
  if (parsed->Has("--up")) {
    auto up = render::ParseUpAxis(parsed->Get("--up"));
    if (!up.ok()) return usage_error(up.status());
    options.up = *up;
  }
  options.title = parsed->Get("--title");
  if (parsed->GetAll("--label").size() > parsed->positional.size()) {
    return usage_error(Status::Error("more --label options than files"));
  }
  auto clips = render::LoadClips(parsed->positional, parsed->GetAll("--label"));
  if (!clips.ok()) {
    std::cerr << "anyrig render: " << clips.status().message() << "\n";
    return 1;
  }
  render::RenderStats stats;
  Status done = render::RenderToFile(*clips, options, output, &stats);
  if (!done.ok()) {
    std::cerr << "anyrig render: " << done.message() << "\n";
    return 1;
  }
  std::cerr << "anyrig render: wrote " << output << " (" << stats.frames << " frame"
            << (stats.frames == 1 ? "" : "s") << " in " << stats.seconds << " s";
  if (stats.frames > 1 && stats.seconds > 0)
    std::cerr << ", " << stats.frames / stats.seconds << " fps";
  std::cerr << ")\n";
  return 0;
}

const CommandRegistration kRender{
    "render", "stick-figure video (.mp4, .gif) or contact sheet (.png) of BVH files", RunRender};

}  // namespace
}  // namespace anyrig::app
