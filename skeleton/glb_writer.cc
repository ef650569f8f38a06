#include "skeleton/glb_writer.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>

#include <nlohmann/json.hpp>

#include "skeleton/bvh.h"
#include "skeleton/file_io.h"

namespace anyrig {
namespace {

constexpr uint32_t kMagic = 0x46546C67;     // "glTF"
constexpr uint32_t kJsonChunk = 0x4E4F534A; // "JSON"
constexpr uint32_t kBinChunk = 0x004E4942;  // "BIN\0"

uint32_t ReadU32(const std::string& b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

void AppendU32(std::string* b, uint32_t v) { b->append(reinterpret_cast<const char*>(&v), 4); }

void AppendFloats(std::string* bin, const std::vector<float>& values) {
  bin->append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
}

}  // namespace

Status WriteGlbWithAnimation(const std::string& in_glb, const std::string& out_glb,
                             const std::string& animation_name,
                             const std::vector<NodeTrack>& tracks, double fps) {
  std::ifstream in(in_glb, std::ios::binary);
  if (!in) return Status::Error(in_glb + ": cannot open");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 20 || ReadU32(bytes, 0) != kMagic) {
    return Status::Error(in_glb + ": not a binary glTF (.glb) file; characters are written as .glb from a .glb");
  }
  if (ReadU32(bytes, 4) != 2) return Status::Error(in_glb + ": glTF version " + std::to_string(ReadU32(bytes, 4)) + ", not 2");
  if (ReadU32(bytes, 8) != bytes.size()) return Status::Error(in_glb + ": damaged (its length field disagrees with its size)");
  const uint32_t json_length = ReadU32(bytes, 12);
  if (ReadU32(bytes, 16) != kJsonChunk || 20 + static_cast<size_t>(json_length) > bytes.size()) {
    return Status::Error(in_glb + ": damaged (no JSON chunk first)");
  }
  nlohmann::json doc = nlohmann::json::parse(bytes.substr(20, json_length), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return Status::Error(in_glb + ": damaged (its JSON chunk does not parse)");
  std::string bin;
  size_t at = 20 + json_length;
  if (at + 8 <= bytes.size()) {
    const uint32_t bin_length = ReadU32(bytes, at);
    if (ReadU32(bytes, at + 4) != kBinChunk || at + 8 + bin_length > bytes.size()) {
      return Status::Error(in_glb + ": damaged (the second chunk is not a binary chunk)");
    }
    bin = bytes.substr(at + 8, bin_length);
  }
  if (fps <= 0 || tracks.empty() || tracks[0].rotations.empty()) {
    return Status::Error(out_glb + ": no motion to write");
  }
  // The GLB's own buffer is buffers[0] without a uri; make it when the file had none.
  if (!doc.contains("buffers") || !doc["buffers"].is_array() || doc["buffers"].empty()) {
    doc["buffers"] = nlohmann::json::array({nlohmann::json::object({{"byteLength", 0}})});
  } else if (doc["buffers"][0].contains("uri")) {
    return Status::Error(in_glb + ": its first buffer is an external file, not the binary chunk");
  }
  std::map<std::string, int> node_index;
  if (doc.contains("nodes")) {
    for (size_t i = 0; i < doc["nodes"].size(); ++i) {
      const auto& n = doc["nodes"][i];
      if (n.contains("name") && n["name"].is_string()) node_index.emplace(n["name"].get<std::string>(), static_cast<int>(i));
    }
  }
  if (doc.contains("animations")) {
    for (const auto& a : doc["animations"]) {
      if (a.value("name", "") == animation_name) {
        return Status::Error(in_glb + ": already has an animation named '" + animation_name + "'");
      }
    }
  }
  while (bin.size() % 4 != 0) bin.push_back('\0');
  auto& views = doc["bufferViews"];
  auto& accessors = doc["accessors"];
  if (!views.is_array()) views = nlohmann::json::array();
  if (!accessors.is_array()) accessors = nlohmann::json::array();
  const auto add_accessor = [&](const std::vector<float>& values, const char* type, int count,
                                const nlohmann::json& extra) {
    const size_t offset = bin.size();
    AppendFloats(&bin, values);
    views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(float)}});
    nlohmann::json acc = {{"bufferView", views.size() - 1}, {"componentType", 5126}, {"count", count}, {"type", type}};
    acc.update(extra);
    accessors.push_back(acc);
    return static_cast<int>(accessors.size() - 1);
  };
  const int frames = static_cast<int>(tracks[0].rotations.size());
  std::vector<float> times(frames);
  for (int t = 0; t < frames; ++t) times[t] = static_cast<float>(t / fps);
  const int input = add_accessor(times, "SCALAR", frames, {{"min", {times.front()}}, {"max", {times.back()}}});
  nlohmann::json samplers = nlohmann::json::array(), channels = nlohmann::json::array();
  const auto add_channel = [&](int node, const char* path, const std::vector<float>& values, const char* type) {
    const int output = add_accessor(values, type, frames, nlohmann::json::object());
    samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", node}, {"path", path}}}});
  };
  for (const NodeTrack& track : tracks) {
    const auto found = node_index.find(track.node);
    if (found == node_index.end()) return Status::Error(in_glb + ": has no node named '" + track.node + "'");
    if (static_cast<int>(track.rotations.size()) != frames || static_cast<int>(track.translations.size()) != frames ||
        static_cast<int>(track.scales.size()) != frames) {
      return Status::Error(out_glb + ": the tracks of '" + track.node + "' have another length");
    }
    std::vector<float> tr, rot, scl;
    bool scaled = false;
    for (int t = 0; t < frames; ++t) {
      for (int k = 0; k < 3; ++k) tr.push_back(static_cast<float>(track.translations[t][k]));
      const Eigen::Quaterniond& q = track.rotations[t];
      for (double v : {q.x(), q.y(), q.z(), q.w()}) rot.push_back(static_cast<float>(v));
      for (int k = 0; k < 3; ++k) {
        scl.push_back(static_cast<float>(track.scales[t][k]));
        scaled = scaled || std::abs(track.scales[t][k] - 1) > 1e-6;
      }
    }
    add_channel(found->second, "translation", tr, "VEC3");
    add_channel(found->second, "rotation", rot, "VEC4");
    if (scaled) add_channel(found->second, "scale", scl, "VEC3");
  }
  if (!doc.contains("animations") || !doc["animations"].is_array()) doc["animations"] = nlohmann::json::array();
  doc["animations"].push_back({{"name", animation_name}, {"samplers", samplers}, {"channels", channels}});
  doc["buffers"][0]["byteLength"] = bin.size();
  std::string json = doc.dump();
  while (json.size() % 4 != 0) json.push_back(' ');
  std::string out;
  AppendU32(&out, kMagic);
  AppendU32(&out, 2);
  AppendU32(&out, static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  AppendU32(&out, static_cast<uint32_t>(json.size()));
  AppendU32(&out, kJsonChunk);
  out += json;
  AppendU32(&out, static_cast<uint32_t>(bin.size()));
  AppendU32(&out, kBinChunk);
  out += bin;
  return WriteFileAtomically(out_glb, out);
}

Status WriteMotionFile(const std::string& out, const std::string& rig_path, const Skeleton& skeleton,
                       const Motion& motion, const std::string& name) {
  if (!IsGlbFile(out)) return WriteBvhFile(out, skeleton, motion);
  if (!IsGlbFile(rig_path)) {
    return Status::Error(out + ": a .glb output copies a .glb character, and the rig " + rig_path +
                         " is not one (write a .bvh instead)");
  }
  auto tracks = SceneNodeTracks(rig_path, motion);
  if (!tracks.ok()) return tracks.status();
  return WriteGlbWithAnimation(rig_path, out, name, *tracks, motion.fps);
}

}  // namespace anyrig
