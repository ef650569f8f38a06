#include "render/renderer.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "render/font.h"
#include "render/manifest_caption.h"
#include "render/png.h"
#include "render/video.h"
#include "skeleton/bvh.h"

namespace anyrig::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

const Rgb kBackground{246, 246, 242};
const Rgb kGrid{150, 150, 145};
const Rgb kFloorLine{160, 160, 155};
const Rgb kShadow{60, 60, 60};
const Rgb kTrail{70, 140, 220};
const Rgb kLeft{35, 95, 215};
const Rgb kRight{215, 75, 35};
const Rgb kCenter{45, 45, 50};
const Rgb kText{35, 35, 35};
const Rgb kLabel{100, 100, 100};
const Rgb kDivider{205, 205, 200};

Rgb BoneColor(Side side) {
  switch (side) {
    case Side::kLeft:
      return kLeft;
    case Side::kRight:
      return kRight;
    default:
      return kCenter;
  }
}

// 1, 2 or 5 times a power of ten, near `x`.
double NiceStep(double x) {
  const double power = std::pow(10.0, std::floor(std::log10(x)));
  const double m = x / power;
  return power * (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0);
}

// Orthographic camera looking at a target that follows the character.
struct Camera {
  Eigen::Vector3d right, up, forward;  // forward points into the screen
  double elevation = 0.0;              // radians above the horizon
};

Camera MakeCamera(View view, const Eigen::Vector2d& facing) {
  // Azimuth of the camera around the vertical, measured from the character's facing.
  double azimuth = 0.0, elevation = 0.0;
  switch (view) {
    case View::kAuto:
      azimuth = 55.0;
      elevation = 22.0;
      break;
    case View::kFront:
      azimuth = 0.0;
      elevation = 0.0;
      break;
    case View::kSide:
      azimuth = 90.0;
      elevation = 0.0;
      break;
    case View::kTop:
      azimuth = 0.0;
      elevation = 90.0;
      break;
  }
  // Facing (x, z) as an angle around Y; the camera sits in front of the character, turned by
  // `azimuth` towards its left (+X for a character facing +Z).
  const double a = std::atan2(facing.x(), facing.y()) + azimuth * kPi / 180.0;
  const double e = elevation * kPi / 180.0;
  Camera camera;
  camera.elevation = e;
  const Eigen::Vector3d to_camera(std::cos(e) * std::sin(a), std::sin(e),
                                  std::cos(e) * std::cos(a));
  camera.forward = -to_camera;
  camera.right = Eigen::Vector3d(std::cos(a), 0.0, -std::sin(a));
  camera.up = camera.right.cross(camera.forward).normalized();
  if (view == View::kTop) {
    // Looking down, the character's facing points up the screen.
    camera.up = Eigen::Vector3d(facing.x(), 0.0, facing.y());
    camera.right = camera.forward.cross(camera.up).normalized();
  }
  return camera;
}

// Everything needed to draw one clip in one panel: the figure, its camera, where the camera
// looks at each frame, and the scale that keeps the whole clip inside the panel.
struct Panel {
  const RenderClip* clip = nullptr;
  StickFigure figure;
  Camera camera;
  std::vector<Eigen::Vector3d> targets;   // [T] smoothed floor point under the motion root
  double scale = 1.0;                     // pixels per unit
  double center_u = 0.0, center_v = 0.0;  // camera-plane point drawn at the panel centre

  double Duration() const { return figure.num_frames / figure.fps; }
  double FrameAt(double seconds) const {
    return std::clamp(seconds * figure.fps, 0.0, static_cast<double>(figure.num_frames - 1));
  }
  Eigen::Vector3d TargetAt(double frame) const {
    const int f0 = static_cast<int>(std::floor(frame));
    const int f1 = std::min(f0 + 1, figure.num_frames - 1);
    return targets[f0] * (1.0 - (frame - f0)) + targets[f1] * (frame - f0);
  }
};

// A rectangle of the output image.
struct Rect {
  int x = 0, y = 0, w = 0, h = 0;
};

Result<Panel> PreparePanel(const RenderClip& clip, const RenderOptions& options) {
  auto figure = BuildStickFigure(clip.skeleton, clip.motion, options.up, options.first_frame,
                                 options.end_frame);
  if (!figure.ok()) return figure.status().WithPrefix(clip.label);
  Panel panel;
  panel.clip = &clip;
  panel.figure = std::move(*figure);
  const StickFigure& f = panel.figure;
  panel.camera = MakeCamera(options.view, f.facing);
  // Follow the root with a moving average over one second, so steps do not shake the view.
  const int T = f.num_frames;
  const int half = std::max(1, static_cast<int>(std::lround(f.fps * 0.5)));
  std::vector<Eigen::Vector3d> prefix(T + 1, Eigen::Vector3d::Zero());
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d& r = f.point(t, f.root_point);
    prefix[t + 1] = prefix[t] + Eigen::Vector3d(r.x(), f.ground, r.z());
  }
  panel.targets.resize(T);
  for (int t = 0; t < T; ++t) {
    // A symmetric window, narrowed at the clip's ends, so steady travel causes no lag there.
    const int w = std::min({half, t, T - 1 - t});
    const int lo = t - w, hi = t + w + 1;
    panel.targets[t] = (prefix[hi] - prefix[lo]) / (hi - lo);
  }
  return panel;
}

// Chooses scale and centre so that every frame of the clip fits `w` x `h` pixels.
void FramePanel(Panel& panel, int w, int h) {
  const StickFigure& f = panel.figure;
  const Camera& c = panel.camera;
  double u_lo = 0.0, u_hi = 0.0, v_lo = 0.0, v_hi = 0.0;  // the floor point is always in view
  const int step = std::max(1, f.num_frames / 300);
  for (int t = 0; t < f.num_frames; t += step) {
    for (int p = 0; p < f.num_points; ++p) {
      if (!f.drawn[p]) continue;
      const Eigen::Vector3d rel = f.point(t, p) - panel.targets[t];
      const double u = rel.dot(c.right), v = rel.dot(c.up);
      u_lo = std::min(u_lo, u), u_hi = std::max(u_hi, u);
      v_lo = std::min(v_lo, v), v_hi = std::max(v_hi, v);
    }
  }
  const double du = std::max(u_hi - u_lo, 0.05 * f.size);
  const double dv = std::max(v_hi - v_lo, 0.05 * f.size);
  panel.scale = std::min(0.86 * w / du, 0.80 * h / dv);
  panel.center_u = 0.5 * (u_lo + u_hi);
  panel.center_v = 0.5 * (v_lo + v_hi);
}

struct Projector {
  const Panel& panel;
  Eigen::Vector3d target;
  double cx, cy;
  Eigen::Vector3d operator()(const Eigen::Vector3d& p) const {  // (x px, y px, depth units)
    const Eigen::Vector3d rel = p - target;
    return Eigen::Vector3d(cx + (rel.dot(panel.camera.right) - panel.center_u) * panel.scale,
                           cy - (rel.dot(panel.camera.up) - panel.center_v) * panel.scale,
                           rel.dot(panel.camera.forward));
  }
};

void DrawFloor(Image& image, const Rect& rect, const Panel& panel, const Projector& project) {
  const StickFigure& f = panel.figure;
  const double step = NiceStep(f.size / 3.0);
  const double line = std::max(0.5, rect.h / 900.0);
  if (panel.camera.elevation < 5.0 * kPi / 180.0) {
    // The floor seen edge-on: a line, with ticks where grid lines cross it so motion shows.
    const Eigen::Vector3d o = project(project.target);
    DrawSegment(image, rect.x, o.y(), rect.x + rect.w, o.y(), line * 1.5, kFloorLine);
    const double half_width = rect.w / panel.scale;
    const Eigen::Vector3d& r = panel.camera.right;
    const double along = project.target.dot(r);
    for (double k = std::floor((along - half_width) / step); k * step <= along + half_width; ++k) {
      const Eigen::Vector3d tick = project(project.target + r * (k * step - along));
      DrawSegment(image, tick.x(), o.y(), tick.x(), o.y() + rect.h * 0.02, line, kFloorLine);
    }
    return;
  }
  // Grid lines in the floor plane, fading with distance from the character.
  const double visible =
      std::max(rect.w, rect.h) / panel.scale / std::max(0.3, std::sin(panel.camera.elevation));
  const double radius = std::min(0.75 * visible, 14.0 * step);
  const Eigen::Vector3d& t = project.target;
  const double x0 = std::floor((t.x() - radius) / step) * step;
  const double z0 = std::floor((t.z() - radius) / step) * step;
  const int n = static_cast<int>(std::ceil(2.0 * radius / step)) + 1;
  for (int i = 0; i <= n; ++i) {
    for (int k = 0; k < n; ++k) {
      for (int axis = 0; axis < 2; ++axis) {
        // Segment k of line i, along x (axis 0) or along z (axis 1).
        Eigen::Vector3d a(x0 + (axis ? i : k) * step, f.ground, z0 + (axis ? k : i) * step);
        Eigen::Vector3d b = a + (axis ? Eigen::Vector3d(0, 0, step) : Eigen::Vector3d(step, 0, 0));
        const double d = ((a + b) * 0.5 - t).norm() / radius;
        if (d >= 1.0) continue;
        const Eigen::Vector3d pa = project(a), pb = project(b);
        DrawSegment(image, pa.x(), pa.y(), pb.x(), pb.y(), line, kGrid,
                    0.55 * (1.0 - d) * (1.0 - d));
      }
    }
  }
}

void DrawPanel(Image& image, const Rect& rect, const Panel& panel, double frame) {
  const StickFigure& f = panel.figure;
  const Projector project{panel, panel.TargetAt(frame), rect.x + rect.w * 0.5,
                          rect.y + rect.h * 0.5};
  DrawFloor(image, rect, panel, project);
  const std::vector<Eigen::Vector3d> points = f.PointsAt(frame);
  const double figure_px = f.size * panel.scale;
  const double bone_radius = std::clamp(figure_px * 0.007, 0.9, 4.0);
  const double dot_radius = bone_radius * 1.6;
  const bool floor_visible = panel.camera.elevation >= 5.0 * kPi / 180.0;

  // Root trail: its floor trace so far, fading into the past.
  const int now = static_cast<int>(std::floor(frame));
  const int trail_step = std::max(1, now / 300);
  for (int t = trail_step; t <= now; t += trail_step) {
    Eigen::Vector3d a = f.point(t - trail_step, f.root_point), b = f.point(t, f.root_point);
    a.y() = b.y() = f.ground;
    const Eigen::Vector3d pa = project(a), pb = project(b);
    const double age = static_cast<double>(now - t) / std::max(1, now);
    DrawSegment(image, pa.x(), pa.y(), pb.x(), pb.y(), std::max(0.8, bone_radius * 0.6), kTrail,
                0.15 + 0.6 * (1.0 - age));
  }

  std::vector<Eigen::Vector3d> screen(f.num_points);
  double depth_lo = 1e300, depth_hi = -1e300;
  for (int p = 0; p < f.num_points; ++p) {
    screen[p] = project(points[p]);
    if (!f.drawn[p]) continue;
    depth_lo = std::min(depth_lo, screen[p].z());
    depth_hi = std::max(depth_hi, screen[p].z());
  }
  if (floor_visible) {
    for (const auto& [a, b] : f.bones) {
      Eigen::Vector3d ga = points[a], gb = points[b];
      ga.y() = gb.y() = f.ground;
      const Eigen::Vector3d pa = project(ga), pb = project(gb);
      DrawSegment(image, pa.x(), pa.y(), pb.x(), pb.y(), bone_radius * 1.3, kShadow, 0.10);
    }
  }
  // Far bones first; far ones fade a little towards the background for depth.
  std::vector<int> order(f.bones.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  auto bone_depth = [&](int i) {
    return screen[f.bones[i].first].z() + screen[f.bones[i].second].z();
  };
  std::sort(order.begin(), order.end(),
            [&](int x, int y) { return bone_depth(x) > bone_depth(y); });
  const double depth_span = std::max(depth_hi - depth_lo, 1e-9);
  for (int i : order) {
    const auto& [a, b] = f.bones[i];
    const double far = (0.5 * bone_depth(i) - depth_lo) / depth_span;
    const Rgb color = Mix(BoneColor(f.bone_sides[i]), kBackground, 0.35 * far);
    DrawSegment(image, screen[a].x(), screen[a].y(), screen[b].x(), screen[b].y(), bone_radius,
                color);
    FillDisc(image, screen[b].x(), screen[b].y(), dot_radius, Mix(color, kCenter, 0.3));
    FillDisc(image, screen[a].x(), screen[a].y(), dot_radius, Mix(color, kCenter, 0.3));
  }
  // Points on no bone (a foot target parented to a hidden root) still show as dots.
  std::vector<bool> on_bone(f.num_points, false);
  for (const auto& [a, b] : f.bones) on_bone[a] = on_bone[b] = true;
  for (int p = 0; p < f.num_points; ++p) {
    if (f.drawn[p] && !on_bone[p])
      FillDisc(image, screen[p].x(), screen[p].y(), dot_radius, kCenter);
  }
}

int TextScaleFor(int height) { return std::max(1, height / 200); }

Result<std::vector<Panel>> PreparePanels(const std::vector<RenderClip>& clips,
                                         const RenderOptions& options) {
  if (clips.empty()) return Status::Error("nothing to render: no clips");
  std::vector<Panel> panels;
  for (const RenderClip& clip : clips) {
    auto panel = PreparePanel(clip, options);
    if (!panel.ok()) return panel.status();
    panels.push_back(std::move(*panel));
  }
  return panels;
}

std::string Title(const std::vector<RenderClip>& clips, const RenderOptions& options) {
  return options.title.empty() ? clips.front().caption : options.title;
}

// Video layout: a title bar on top, then one panel per clip, side by side.
struct VideoLayout {
  int title_height = 0;
  int text_scale = 1;
  std::vector<Rect> panels;
};

VideoLayout LayOutVideo(int width, int height, int count, bool has_title) {
  VideoLayout layout;
  layout.text_scale = TextScaleFor(height);
  layout.title_height = has_title ? (kCellHeight + 3) * layout.text_scale : 0;
  for (int i = 0; i < count; ++i) {
    const int x0 = width * i / count, x1 = width * (i + 1) / count;
    layout.panels.push_back(Rect{x0, layout.title_height, x1 - x0, height - layout.title_height});
  }
  return layout;
}

void DrawVideoFrame(Image& image, const std::vector<Panel>& panels, const VideoLayout& layout,
                    const std::string& title, double seconds) {
  image.Fill(kBackground);
  const int s = layout.text_scale;
  for (size_t i = 0; i < panels.size(); ++i) {
    const Rect& r = layout.panels[i];
    const Panel& panel = panels[i];
    const double frame = panel.FrameAt(seconds);
    // Each panel is drawn on its own canvas so that nothing spills into its neighbours.
    Image cell(r.w, r.h, kBackground);
    DrawPanel(cell, Rect{0, 0, r.w, r.h}, panel, frame);
    if (i > 0) FillRect(cell, 0, 0, 1, r.h, kDivider);
    const int pad = 2 * s + 2;
    DrawText(cell, pad, pad, FitText(panel.clip->label, s, r.w - 2 * pad), s, kLabel);
    char counter[64];
    std::snprintf(counter, sizeof(counter), "%d/%d  %.2fs", static_cast<int>(std::lround(frame)),
                  panel.figure.num_frames, frame / panel.figure.fps);
    DrawText(cell, pad, r.h - pad - kGlyphHeight * s, counter, s, kLabel);
    image.Paste(cell, r.x, r.y);
  }
  if (layout.title_height > 0) {
    const std::string text = FitText(title, s, image.width - 4 * s);
    DrawText(image, (image.width - TextWidth(text, s)) / 2, 2 * s, text, s, kText);
  }
}

void DefaultVideoSize(const RenderOptions& options, int* width, int* height) {
  *width = options.width > 0 ? options.width : 640;
  *height = options.height > 0 ? options.height : 360;
}

}  // namespace

Result<View> ParseView(const std::string& text) {
  if (text == "auto") return View::kAuto;
  if (text == "front") return View::kFront;
  if (text == "side") return View::kSide;
  if (text == "top") return View::kTop;
  return Status::Error("--view: expected auto, front, side or top, got '" + text + "'");
}

Result<UpAxis> ParseUpAxis(const std::string& text) {
  if (text == "auto") return UpAxis::kAuto;
  if (text == "y" || text == "Y") return UpAxis::kY;
  if (text == "z" || text == "Z") return UpAxis::kZ;
  return Status::Error("--up: expected auto, y or z, got '" + text + "'");
}

Status ParseSize(const std::string& text, int* width, int* height) {
  int w = 0, h = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 16 || h < 16 || w > 8192 ||
      h > 8192) {
    return Status::Error("--size: expected WxH with 16..8192 pixels each, got '" + text + "'");
  }
  *width = w;
  *height = h;
  return Status::Ok();
}

Status ParseFrameRange(const std::string& text, int* first, int* end) {
  const size_t colon = text.find(':');
  auto bad = [&text]() {
    return Status::Error("--frames: expected a:b, a: or :b with 0 <= a < b, got '" + text + "'");
  };
  if (colon == std::string::npos) return bad();
  auto parse = [](const std::string& s, int fallback, int* out) {
    if (s.empty()) {
      *out = fallback;
      return true;
    }
    if (s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) return false;
    *out = std::stoi(s);
    return true;
  };
  int a = 0, b = -1;
  if (!parse(text.substr(0, colon), 0, &a) || !parse(text.substr(colon + 1), -1, &b)) return bad();
  if (b >= 0 && b <= a) return bad();
  *first = a;
  *end = b;
  return Status::Ok();
}

Result<double> ParseFps(const std::string& text, const std::string& option) {
  char* end = nullptr;
  const double fps = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !(fps > 0.0) || fps > 240.0) {
    return Status::Error(option + ": expected a number in (0, 240], got '" + text + "'");
  }
  return fps;
}

Result<std::vector<RenderClip>> LoadClips(const std::vector<std::string>& paths,
                                          const std::vector<std::string>& labels) {
  if (labels.size() > paths.size()) return Status::Error("more --label options than files");
  std::vector<RenderClip> clips;
  for (size_t i = 0; i < paths.size(); ++i) {
    Result<BvhFile> file = ReadBvhFile(paths[i]);
    if (!file.ok()) return file.status();
    RenderClip clip;
    clip.label = i < labels.size() ? labels[i] : std::filesystem::path(paths[i]).filename().string();
    clip.caption = FindManifestCaption(paths[i]);
    clip.skeleton = std::move(file->skeleton);
    clip.motion = std::move(file->motion);
    clips.push_back(std::move(clip));
  }
  return clips;
}

Result<Image> RenderFrame(const std::vector<RenderClip>& clips, const RenderOptions& options,
                          double seconds) {
  auto panels = PreparePanels(clips, options);
  if (!panels.ok()) return panels.status();
  int width, height;
  DefaultVideoSize(options, &width, &height);
  const std::string title = Title(clips, options);
  const VideoLayout layout =
      LayOutVideo(width, height, static_cast<int>(clips.size()), !title.empty());
  for (size_t i = 0; i < panels->size(); ++i) {
    FramePanel((*panels)[i], layout.panels[i].w, layout.panels[i].h);
  }
  Image image(width, height, kBackground);
  DrawVideoFrame(image, *panels, layout, title, seconds);
  return image;
}

Result<Image> RenderContactSheet(const std::vector<RenderClip>& clips,
                                 const RenderOptions& options) {
  auto prepared = PreparePanels(clips, options);
  if (!prepared.ok()) return prepared.status();
  std::vector<Panel>& panels = *prepared;
  const int columns = std::clamp(options.sheet_frames, 1, 64);
  const int rows = static_cast<int>(panels.size());
  const std::string title = Title(clips, options);
  // Each row: a header line (label and caption) over its cells.
  int cell_w = 220, cell_h = 220;
  if (options.width > 0) cell_w = std::max(16, options.width / columns);
  const int scale_guess =
      TextScaleFor(std::max(cell_h, options.height > 0 ? options.height / rows : cell_h));
  const int s = std::max(1, std::min(scale_guess, 2));
  const int header_h = (kCellHeight + 3) * s;
  const int title_h = title.empty() || rows == 1 ? 0 : (kCellHeight + 3) * s;
  if (options.height > 0) cell_h = std::max(16, (options.height - title_h) / rows - header_h);
  const int width = options.width > 0 ? options.width : cell_w * columns;
  const int height = options.height > 0 ? options.height : title_h + rows * (header_h + cell_h);
  Image image(width, height, kBackground);
  if (title_h > 0) {
    const std::string text = FitText(title, s, width - 4 * s);
    DrawText(image, (width - TextWidth(text, s)) / 2, 2 * s, text, s, kText);
  }
  for (int row = 0; row < rows; ++row) {
    Panel& panel = panels[row];
    FramePanel(panel, cell_w, cell_h);
    const int top = title_h + row * (header_h + cell_h);
    std::string header = panel.clip->label;
    const std::string caption =
        rows == 1 && !options.title.empty() ? options.title : panel.clip->caption;
    if (!caption.empty()) header += ": " + caption;
    DrawText(image, 3 * s, top + 2 * s, FitText(header, s, width - 6 * s), s, kText);
    const int T = panel.figure.num_frames;
    for (int col = 0; col < columns; ++col) {
      const int frame =
          columns == 1 ? 0 : static_cast<int>(std::lround(col * (T - 1.0) / (columns - 1)));
      Image cell(cell_w, cell_h, kBackground);
      DrawPanel(cell, Rect{0, 0, cell_w, cell_h}, panel, frame);
      if (col > 0) FillRect(cell, 0, 0, 1, cell_h, kDivider);
      DrawText(cell, 3 * s, cell_h - (kGlyphHeight + 3) * s,
               "frame " + std::to_string(frame + options.first_frame), s, kLabel);
      image.Paste(cell, col * cell_w, top + header_h);
    }
    FillRect(image, 0, top + header_h + cell_h - 1, width, top + header_h + cell_h, kDivider);
  }
  return image;
}

Status RenderToFile(const std::vector<RenderClip>& clips, const RenderOptions& options,
                    const std::string& path, RenderStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  auto finish = [&](int frames) {
    if (stats) {
      stats->frames = frames;
      stats->seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
  };
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (lower.size() > 4 && lower.compare(lower.size() - 4, 4, ".png") == 0) {
    auto sheet = RenderContactSheet(clips, options);
    if (!sheet.ok()) return sheet.status();
    Status written = WritePngFile(path, *sheet);
    finish(1);
    return written;
  }
  auto format = VideoFormatForPath(path);
  if (!format.ok()) return Status::Error(path + ": unknown output type (use .png, .mp4 or .gif)");
  auto prepared = PreparePanels(clips, options);
  if (!prepared.ok()) return prepared.status();
  std::vector<Panel>& panels = *prepared;
  int width, height;
  DefaultVideoSize(options, &width, &height);
  if (*format == VideoFormat::kMp4) {
    width += width % 2;  // H.264 4:2:0 needs even sizes
    height += height % 2;
  }
  double fps = options.fps;
  double duration = 0.0;
  for (const Panel& panel : panels) {
    if (options.fps <= 0.0) fps = std::max(fps, std::min(panel.figure.fps, 30.0));
    duration = std::max(duration, panel.Duration());
  }
  const int frames = std::max(1, static_cast<int>(std::lround(duration * fps)));
  const std::string title = Title(clips, options);
  const VideoLayout layout =
      LayOutVideo(width, height, static_cast<int>(panels.size()), !title.empty());
  for (size_t i = 0; i < panels.size(); ++i)
    FramePanel(panels[i], layout.panels[i].w, layout.panels[i].h);
  auto encoder = VideoEncoder::Open(path, width, height, fps);
  if (!encoder.ok()) return encoder.status();
  Image image(width, height, kBackground);
  for (int k = 0; k < frames; ++k) {
    DrawVideoFrame(image, panels, layout, title, k / fps);
    Status added = (*encoder)->AddFrame(image);
    if (!added.ok()) return added;
  }
  Status done = (*encoder)->Finish();
  finish(frames);
  return done;
}

}  // namespace anyrig::render
