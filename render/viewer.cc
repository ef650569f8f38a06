#include "render/viewer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "render/output_file.h"
#include "render/stick_figure.h"

#ifndef ANYRIG_SOURCE_DIR
#define ANYRIG_SOURCE_DIR "."
#endif

namespace anyrig::render {
namespace {

// A JSON string literal, safe inside a <script> element too ("</" cannot close it).
std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = text[i];
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '/' && i > 0 && text[i - 1] == '<') {
      out += "\\/";
    } else if (c < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

std::string Number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", x);
  return buffer;
}

// The player: reads window.ANYRIG_CLIPS, builds one three.js scene with every clip side by
// side (each scaled to unit size), and reports its state in document.title and #status so a
// headless browser can tell a working page from a broken one.
const char* const kPlayerJs = R"JS(
(function () {
  'use strict';
  const statusBox = document.getElementById('status');
  function report(state, text) {
    statusBox.dataset.state = state;
    statusBox.textContent = text;
    document.title = 'anyrig view: ' + state + (state === 'ok' ? '' : ': ' + text);
    if (state !== 'ok') statusBox.className = 'error';
  }
  window.addEventListener('error', function (e) { report('error', String(e.message)); });
  try {
    if (window.ANYRIG_ERRORS.length) throw new Error(window.ANYRIG_ERRORS[0]);
    if (typeof THREE === 'undefined') throw new Error('three.js bundle is missing');
    const clips = window.ANYRIG_CLIPS;
    if (!clips || !clips.length) throw new Error('no clips in the page');
    const SIDE_COLORS = [0x2d2d32, 0x235fd7, 0xd74b23];  // centre, left, right
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    const view = document.getElementById('view');
    view.appendChild(renderer.domElement);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf6f6f2);
    scene.add(new THREE.AmbientLight(0xffffff, 0.75));
    const sun = new THREE.DirectionalLight(0xffffff, 0.9);
    sun.position.set(2, 4, 3);
    scene.add(sun);
    const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 200);
    const controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.enableDamping = true;

    // Clips stand on a grid of spots, each scaled to unit size: a row for up to three, else
    // about square.
    const spacing = 1.6, cell = 0.1;
    const columns = clips.length <= 3 ? clips.length : Math.ceil(Math.sqrt(clips.length));
    const rows = Math.ceil(clips.length / columns);
    const up = new THREE.Vector3(0, 1, 0);
    const models = clips.map(function (clip, index) {
      const P = clip.points, unit = 1 / clip.size;
      const spotX = (index % columns - (columns - 1) / 2) * spacing;
      const spotZ = (Math.floor(index / columns) - (rows - 1) / 2) * spacing;
      const group = new THREE.Group();
      scene.add(group);
      const grid = new THREE.GridHelper(1.4, 14, 0xb4b4ae, 0xd4d4ce);
      grid.position.set(spotX, 0, spotZ);
      scene.add(grid);
      const radius = 0.012;
      const boneGeometry = new THREE.CylinderGeometry(radius, radius, 1, 8, 1);
      boneGeometry.translate(0, 0.5, 0);
      const jointGeometry = new THREE.SphereGeometry(radius * 1.7, 12, 8);
      const bones = new THREE.InstancedMesh(boneGeometry,
          new THREE.MeshLambertMaterial({ color: 0xffffff }), clip.bones.length);
      const joints = new THREE.InstancedMesh(jointGeometry,
          new THREE.MeshBasicMaterial({ color: 0xffffff }), P);
      const color = new THREE.Color();
      clip.bones.forEach(function (bone, i) { bones.setColorAt(i, color.setHex(SIDE_COLORS[clip.sides[i]])); });
      const jointSide = new Array(P).fill(0);
      clip.bones.forEach(function (bone, i) { jointSide[bone[1]] = clip.sides[i]; });
      for (let p = 0; p < P; ++p) joints.setColorAt(p, color.setHex(SIDE_COLORS[jointSide[p]]));
      group.add(bones, joints);
      // The clip starts on its spot. In place, the root's travel is taken out and the grid
      // slides under the character instead (a treadmill), so every clip stays in view.
      const q = clip.quantum * unit;
      const origin = [clip.positions[clip.root * 3], clip.positions[clip.root * 3 + 2]];
      const travel = [0, 0];
      function place(frame, inPlace) {
        const i = (frame * P + clip.root) * 3;
        travel[0] = inPlace ? (clip.positions[i] - origin[0]) * q : 0;
        travel[1] = inPlace ? (clip.positions[i + 2] - origin[1]) * q : 0;
        grid.position.set(spotX - (travel[0] % cell), 0, spotZ - (travel[1] % cell));
      }
      function position(frame, p, out) {
        const i = (frame * P + p) * 3;
        return out.set(spotX + (clip.positions[i] - origin[0]) * q - travel[0], clip.positions[i + 1] * q,
                       spotZ + (clip.positions[i + 2] - origin[1]) * q - travel[1]);
      }
      return { clip: clip, bones: bones, joints: joints, place: place, position: position };
    });

    const duration = Math.max.apply(null, clips.map(function (c) { return c.frames / c.fps; }));
    const a = new THREE.Vector3(), b = new THREE.Vector3(), dir = new THREE.Vector3();
    const m = new THREE.Matrix4(), rot = new THREE.Quaternion(), scale = new THREE.Vector3();
    function pose(seconds, inPlace) {
      models.forEach(function (model) {
        const clip = model.clip;
        const frame = Math.min(clip.frames - 1, Math.max(0, Math.round(seconds * clip.fps)));
        model.place(frame, inPlace);
        clip.bones.forEach(function (bone, i) {
          model.position(frame, bone[0], a);
          model.position(frame, bone[1], b);
          dir.subVectors(b, a);
          const length = dir.length();
          rot.setFromUnitVectors(up, length > 1e-9 ? dir.divideScalar(length) : up);
          m.compose(a, rot, scale.set(1, Math.max(length, 1e-6), 1));
          model.bones.setMatrixAt(i, m);
        });
        for (let p = 0; p < clip.points; ++p) {
          model.position(frame, p, a);
          const s = clip.drawn[p] ? 1 : 0;
          m.compose(a, rot.identity(), scale.set(s, s, s));
          model.joints.setMatrixAt(p, m);
        }
        model.bones.instanceMatrix.needsUpdate = true;
        model.joints.instanceMatrix.needsUpdate = true;
      });
    }

    const playButton = document.getElementById('play');
    const timeline = document.getElementById('timeline');
    const speed = document.getElementById('speed');
    const follow = document.getElementById('follow');
    const clock = document.getElementById('clock');
    timeline.max = String(duration);
    timeline.step = String(1 / Math.max.apply(null, clips.map(function (c) { return c.fps; })));
    let playing = true, seconds = 0, last = performance.now();
    playButton.onclick = function () { playing = !playing; playButton.textContent = playing ? 'pause' : 'play'; };
    timeline.oninput = function () { seconds = parseFloat(timeline.value); playing = false; playButton.textContent = 'play'; };
    window.addEventListener('keydown', function (e) { if (e.code === 'Space') { playButton.onclick(); e.preventDefault(); } });

    function resize() {
      const w = view.clientWidth || window.innerWidth, h = view.clientHeight || window.innerHeight;
      renderer.setSize(w, h);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
    window.addEventListener('resize', resize);
    resize();
    const extent = Math.max(columns, rows) * spacing;
    camera.position.set(0.35 * extent, 0.5 + 0.3 * extent, 0.9 + 0.75 * extent);
    controls.target.set(0, 0.4, 0);
    function draw() {
      pose(seconds, follow.checked);
      controls.update();
      renderer.render(scene, camera);
      timeline.value = String(seconds);
      clock.textContent = seconds.toFixed(2) + ' / ' + duration.toFixed(2) + ' s';
    }
    draw();
    if (window.location.hash === '#still') {
      // For headless checks: how many pixels of the drawing show the skeleton's blue or red.
      const gl = renderer.getContext();
      const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
      const rgba = new Uint8Array(w * h * 4);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
      let count = 0;
      for (let i = 0; i < rgba.length; i += 4) {
        const r = rgba[i], b = rgba[i + 2];
        if ((b > 150 && r < 120) || (r > 150 && b < 120)) ++count;
      }
      statusBox.dataset.skeletonPixels = String(count);
    }
    statusBox.title = clips.map(function (c) { return c.label + ': ' + c.frames + ' frames, ' + c.joints + ' joints'; }).join('\n');
    report('ok', clips.length + (clips.length === 1 ? ' clip' : ' clips'));
    function tick(now) {
      const dt = Math.min(0.1, (now - last) / 1000);
      last = now;
      if (playing) {
        seconds += dt * parseFloat(speed.value);
        if (seconds > duration) seconds = 0;
      }
      draw();
      requestAnimationFrame(tick);
    }
    // "#still" shows the first frame only, redrawn for a few frames until it reaches the
    // screen, with no endless animation loop: quick for headless checks.
    const still = window.location.hash === '#still';
    let stillFrames = 0;
    function redraw() { draw(); if (++stillFrames < 5) requestAnimationFrame(redraw); }
    requestAnimationFrame(still ? redraw : tick);
  } catch (e) {
    report('error', String(e && e.message ? e.message : e));
  }
})();
)JS";

const char* const kPageHead = R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>anyrig view: loading</title>
<style>
html, body { margin: 0; height: 100%; overflow: hidden; font: 14px sans-serif; background: #f6f6f2; color: #222; }
#view { position: absolute; inset: 0; }
#top { position: absolute; top: 8px; left: 12px; right: 12px; pointer-events: none; }
#top h1 { font-size: 16px; margin: 0 0 4px 0; font-weight: 600; }
#top .clip { color: #555; }
#bar { position: absolute; left: 12px; right: 12px; bottom: 10px; display: flex; gap: 10px; align-items: center;
       background: rgba(255,255,255,0.8); padding: 6px 10px; border-radius: 6px; }
#timeline { flex: 1; }
#status { position: absolute; right: 12px; top: 8px; font-size: 12px; color: #777; }
#status.error { color: #fff; background: #b00; padding: 4px 8px; border-radius: 4px; }
</style></head><body>
<div id="view"></div>
<script>
// Errors of the scripts below (the bundle, the data) are kept for the player to report.
window.ANYRIG_ERRORS = [];
window.addEventListener('error', function (e) {
  window.ANYRIG_ERRORS.push(String(e.message));
  document.title = 'anyrig view: error: ' + e.message;
});
</script>
)HTML";

std::string ReadText(const std::string& path, bool* ok) {
  std::ifstream in(path, std::ios::binary);
  *ok = static_cast<bool>(in);
  std::ostringstream text;
  if (in) text << in.rdbuf();
  return text.str();
}

std::string EscapeHtml(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

std::string DefaultThreeBundlePath() {
  const char* env = std::getenv("ANYRIG_THREE_JS");
  if (env && *env) return env;
  return std::string(ANYRIG_SOURCE_DIR) + "/third_party/npm/anyrig-three.js";
}

Result<std::string> ViewerClipJson(const RenderClip& clip, const ViewerOptions& options) {
  auto built = BuildStickFigure(clip.skeleton, clip.motion, options.up, options.first_frame,
                                options.end_frame);
  if (!built.ok()) return built.status().WithPrefix(clip.label);
  const StickFigure& f = *built;
  const double fps = std::min(f.fps, options.max_fps > 0 ? options.max_fps : f.fps);
  const int frames = std::max(1, static_cast<int>(std::lround(f.num_frames * fps / f.fps)));
  // Positions as integers in units of size / 10^4 (floor at 0): compact and exact enough.
  const double quantum = f.size * 1e-4;
  std::string json =
      "{\"label\":" + JsonString(clip.label) + ",\"caption\":" + JsonString(clip.caption) +
      ",\"fps\":" + Number(fps) + ",\"frames\":" + std::to_string(frames) +
      ",\"joints\":" + std::to_string(clip.skeleton.num_joints()) +
      ",\"points\":" + std::to_string(f.num_points) + ",\"root\":" + std::to_string(f.root_point) +
      ",\"size\":1,\"quantum\":" + Number(quantum / f.size) + ",\"bones\":[";
  for (size_t i = 0; i < f.bones.size(); ++i) {
    json += (i ? ",[" : "[") + std::to_string(f.bones[i].first) + "," +
            std::to_string(f.bones[i].second) + "]";
  }
  json += "],\"sides\":[";
  for (size_t i = 0; i < f.bone_sides.size(); ++i) {
    json += (i ? "," : "") + std::to_string(static_cast<int>(f.bone_sides[i]));
  }
  json += "],\"drawn\":[";
  for (int p = 0; p < f.num_points; ++p)
    json += (p ? "," : "") + std::string(f.drawn[p] ? "1" : "0");
  json += "],\"positions\":[";
  std::string numbers;
  numbers.reserve(static_cast<size_t>(frames) * f.num_points * 3 * 6);
  for (int k = 0; k < frames; ++k) {
    const std::vector<Eigen::Vector3d> points = f.PointsAt(k * f.fps / fps);
    for (int p = 0; p < f.num_points; ++p) {
      const Eigen::Vector3d v(points[p].x(), points[p].y() - f.ground, points[p].z());
      for (int c = 0; c < 3; ++c) {
        if (!numbers.empty()) numbers += ',';
        numbers += std::to_string(std::lround(v[c] / quantum));
      }
    }
  }
  json += numbers + "]}";
  return json;
}

Result<std::string> BuildViewerPage(const std::vector<RenderClip>& clips,
                                    const ViewerOptions& options) {
  if (clips.empty()) return Status::Error("nothing to view: no clips");
  const std::string bundle_path =
      options.three_js.empty() ? DefaultThreeBundlePath() : options.three_js;
  bool found = false;
  const std::string bundle = ReadText(bundle_path, &found);
  if (!found || bundle.empty()) {
    return Status::Error(bundle_path +
                         ": three.js bundle not found; run scripts/prepare-viewer.sh "
                         "(or set ANYRIG_THREE_JS)");
  }
  std::string data = "window.ANYRIG_CLIPS = [";
  for (size_t i = 0; i < clips.size(); ++i) {
    auto json = ViewerClipJson(clips[i], options);
    if (!json.ok()) return json.status();
    data += (i ? ",\n" : "\n") + *json;
  }
  data += "];\n";
  const std::string title = options.title.empty() ? clips.front().caption : options.title;
  std::string page = kPageHead;
  page += "<div id=\"top\"><h1>" + EscapeHtml(title.empty() ? "anyrig view" : title) + "</h1>";
  for (const RenderClip& clip : clips) {
    page += "<div class=\"clip\">" + EscapeHtml(clip.label) +
            (clip.caption.empty() || clip.caption == title ? "" : ": " + EscapeHtml(clip.caption)) +
            "</div>";
  }
  page +=
      "</div>\n<div id=\"status\" data-state=\"loading\">loading</div>\n"
      "<div id=\"bar\"><button id=\"play\">pause</button>"
      "<input id=\"timeline\" type=\"range\" min=\"0\" value=\"0\">"
      "<span id=\"clock\"></span>"
      "<label>speed <select id=\"speed\"><option value=\"0.25\">0.25x</option>"
      "<option value=\"0.5\">0.5x</option><option value=\"1\" selected>1x</option>"
      "<option value=\"2\">2x</option></select></label>"
      "<label><input id=\"follow\" type=\"checkbox\" checked> in place</label></div>\n";
  // The bundle must not end the script element early; it contains no "</script" today.
  std::string safe_bundle = bundle;
  for (size_t at = safe_bundle.find("</script"); at != std::string::npos;
       at = safe_bundle.find("</script", at)) {
    safe_bundle.replace(at, 2, "<\\/");
  }
  page += "<script>\n" + safe_bundle + "\n</script>\n<script>\n" + data + "</script>\n<script>" +
          kPlayerJs + "</script>\n</body></html>\n";
  return page;
}

Status WriteViewerPage(const std::vector<RenderClip>& clips, const ViewerOptions& options,
                       const std::string& path) {
  auto page = BuildViewerPage(clips, options);
  if (!page.ok()) return page.status();
  return WriteFileAtomically(path, *page);
}

}  // namespace anyrig::render
