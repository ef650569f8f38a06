// Skeleton benchmark: BVH parse and write throughput, forward kinematics and feature extraction
// rates over every clip in the data manifest, single thread.
//
//   bench_skeleton [DATA_DIR] [--repeat N]     (DATA_DIR default: ANYRIG_SHARED_DIR/data)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/canonical.h"
#include "skeleton/features.h"
#include "skeleton/kinematics.h"
#include "skeleton/rig_profile.h"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

std::string Field(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\": \"";
  const size_t a = json.find(tag);
  if (a == std::string::npos) return "";
  const size_t b = json.find('"', a + tag.size());
  return json.substr(a + tag.size(), b - a - tag.size());
}

void Row(const char* what, double rate, const char* unit, const std::string& note) {
  std::printf("| %-38s | %12.1f | %-9s | %s\n", what, rate, unit, note.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = std::string(ANYRIG_SHARED_DIR) + "/data";
  int repeat = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: bench_skeleton [DATA_DIR] [--repeat N]\n  DATA_DIR default: %s\n  --repeat "
          "default: 3\n",
          data.c_str());
      return 0;
    } else {
      data = a;
    }
  }
  std::ifstream manifest(data + "/manifest.jsonl");
  if (!manifest) {
    std::fprintf(stderr, "bench_skeleton: cannot open %s/manifest.jsonl\n", data.c_str());
    return 1;
  }
  // Load every file into memory first so the parse rate excludes disk reads.
  std::vector<std::pair<std::string, std::string>> files;  // name, text
  size_t total_bytes = 0;
  std::string line;
  while (std::getline(manifest, line)) {
    const std::string file = Field(line, "file");
    if (file.empty()) continue;
    std::ifstream in(data + "/" + file, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    files.emplace_back(file, ss.str());
    total_bytes += files.back().second.size();
  }
  std::printf("anyrig skeleton benchmark: %zu files, %.1f MB, best of %d runs, 1 thread\n\n",
              files.size(), total_bytes / 1e6, repeat);

  // Parse.
  std::vector<anyrig::BvhFile> parsed;
  double best_parse = 1e300;
  long total_frames = 0, total_joint_frames = 0;
  for (int r = 0; r < repeat; ++r) {
    std::vector<anyrig::BvhFile> run;
    run.reserve(files.size());
    const auto start = Clock::now();
    for (const auto& [name, text] : files) {
      anyrig::Result<anyrig::BvhFile> f = anyrig::ReadBvhString(text, name);
      if (!f.ok()) {
        std::fprintf(stderr, "bench_skeleton: %s\n", f.status().message().c_str());
        return 1;
      }
      run.push_back(std::move(f).value());
    }
    best_parse = std::min(best_parse, Seconds(start));
    if (r == 0) parsed = std::move(run);
  }
  for (const anyrig::BvhFile& f : parsed) {
    total_frames += f.motion.num_frames;
    total_joint_frames += static_cast<long>(f.motion.num_frames) * f.skeleton.num_joints();
  }

  // Write (keep layout).
  double best_write = 1e300;
  size_t written_bytes = 0;
  for (int r = 0; r < repeat; ++r) {
    size_t bytes = 0;
    const auto start = Clock::now();
    for (const anyrig::BvhFile& f : parsed)
      bytes += anyrig::WriteBvhString(f.skeleton, f.motion).size();
    best_write = std::min(best_write, Seconds(start));
    written_bytes = bytes;
  }

  // Forward kinematics.
  double best_fk = 1e300;
  double sink = 0;
  for (int r = 0; r < repeat; ++r) {
    const auto start = Clock::now();
    for (const anyrig::BvhFile& f : parsed) {
      const anyrig::WorldMotion w = anyrig::ForwardKinematics(f.skeleton, f.motion);
      if (!w.positions.empty()) sink += w.positions.back().x();
    }
    best_fk = std::min(best_fk, Seconds(start));
  }

  // Canonical form (rig profile from configs/rigs where one matches, else the default), then
  // the 26-D dynamic features of the canonical motion, as the data pipeline does.
  std::vector<anyrig::RigProfile> profiles;
  const std::string profiles_dir = std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs";
  if (anyrig::Result<std::vector<anyrig::RigProfile>> loaded =
          anyrig::LoadRigProfiles(profiles_dir);
      loaded.ok()) {
    profiles = std::move(loaded).value();
  } else {
    std::fprintf(stderr, "bench_skeleton: no rig profiles (%s); using the default profile\n",
                 loaded.status().message().c_str());
  }
  std::vector<anyrig::CanonicalRig> rigs;
  rigs.reserve(parsed.size());
  const auto rig_start = Clock::now();
  for (const anyrig::BvhFile& f : parsed) {
    const anyrig::RigProfile* match = anyrig::FindRigProfile(profiles, f.skeleton);
    anyrig::Result<anyrig::CanonicalRig> rig = anyrig::MakeCanonicalRig(
        f.skeleton, f.motion, match ? *match : anyrig::DefaultRigProfile());
    if (!rig.ok()) {
      std::fprintf(stderr, "bench_skeleton: canonical rig: %s\n", rig.status().message().c_str());
      return 1;
    }
    rigs.push_back(std::move(rig).value());
  }
  const double rig_seconds = Seconds(rig_start);
  double best_canonical = 1e300;
  std::vector<anyrig::Motion> canonical(parsed.size());
  for (int r = 0; r < repeat; ++r) {
    const auto start = Clock::now();
    for (size_t i = 0; i < parsed.size(); ++i) {
      const double ground = anyrig::EstimateGroundLevel(rigs[i], parsed[i].motion);
      canonical[i] = anyrig::ToCanonical(rigs[i], parsed[i].motion, ground);
    }
    best_canonical = std::min(best_canonical, Seconds(start));
  }
  double best_features = 1e300;
  for (int r = 0; r < repeat; ++r) {
    anyrig::FeatureExtractor extractor;
    anyrig::DynamicFeatures features;
    const auto start = Clock::now();
    for (size_t i = 0; i < parsed.size(); ++i) {
      const anyrig::Status s = extractor.Extract(rigs[i].skeleton, canonical[i], &features);
      if (!s.ok()) {
        std::fprintf(stderr, "bench_skeleton: features: %s\n", s.message().c_str());
        return 1;
      }
      if (!features.values.empty()) sink += features.values.back();
    }
    best_features = std::min(best_features, Seconds(start));
  }

  std::printf("| %-38s | %12s | %-9s | %s\n", "what", "rate", "unit", "note");
  std::printf("|%s|%s|%s|%s\n", std::string(40, '-').c_str(), std::string(14, '-').c_str(),
              std::string(11, '-').c_str(), std::string(40, '-').c_str());
  char note[160];
  std::snprintf(note, sizeof(note), "%.1f MB in %.3f s (from memory)", total_bytes / 1e6,
                best_parse);
  Row("BVH parse", total_bytes / 1e6 / best_parse, "MB/s", note);
  Row("BVH parse", total_frames / best_parse, "frames/s", std::to_string(total_frames) + " frames");
  std::snprintf(note, sizeof(note), "%.1f MB in %.3f s (keep layout, to a string)",
                written_bytes / 1e6, best_write);
  Row("BVH write", written_bytes / 1e6 / best_write, "MB/s", note);
  std::snprintf(note, sizeof(note), "%.2e joint-frames/s", total_joint_frames / best_fk);
  Row("forward kinematics", total_frames / best_fk, "frames/s", note);
  std::snprintf(note, sizeof(note),
                "ground + ToCanonical; rigs built once in %.2f s (%zu profiles)", rig_seconds,
                profiles.size());
  Row("canonical form", total_frames / best_canonical, "frames/s", note);
  std::snprintf(note, sizeof(note), "%.2e joint-frames/s, 26 channels, canonical motion",
                total_joint_frames / best_features);
  Row("feature extraction (FeatureExtractor)", total_frames / best_features, "frames/s", note);
  if (sink == 12345.678) std::printf("\n");  // keeps the work observable
  return 0;
}
