#include "train/corpus.h"

#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "skeleton/bvh.h"
#include "skeleton/feature_path.h"
#include "skeleton/mirror.h"
#include "skeleton/resample.h"
#include "skeleton/root_travel.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::train {
namespace {

constexpr int kCacheVersion = 3;  // 2: End Sites; 3: resampling keeps a last frame 1% short

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? "\n" : "") + v[i];
  return out;
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur)) out.push_back(cur);
  return out;
}

// Size and modification time (ns): a clip edited in place invalidates the cache.
std::string FileStamp(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) return "missing";
  return std::to_string(st.st_size) + "@" + std::to_string(st.st_mtim.tv_sec) + "." +
         std::to_string(st.st_mtim.tv_nsec);
}

struct Selected {
  std::string path, file, species, family, split, skeleton;
  std::vector<std::string> captions;
};

Result<std::vector<Selected>> SelectClips(const CorpusOptions& o) {
  std::vector<Selected> out;
  if (!o.manifest.empty()) {
    auto entries = ReadManifest(o.manifest);
    if (!entries.ok()) return entries.status();
    for (const ManifestEntry& e : *entries) {
      if (std::find(o.splits.begin(), o.splits.end(), e.split) == o.splits.end()) continue;
      const std::string path = ManifestClipPath(o.manifest, e);
      out.push_back({path, e.file, e.species, e.family, e.split, e.skeleton,
                     e.captions});
    }
    if (out.empty()) {
      return Status::Error(o.manifest + ": no clip in split(s) " + Join(o.splits));
    }
  } else {
    DIR* dir = opendir(o.folder.c_str());
    if (dir == nullptr) return Status::Error(o.folder + ": not a readable folder");
    std::vector<std::string> names;
    while (dirent* d = readdir(dir)) {
      const std::string n = d->d_name;
      if (n.size() > 4 && n.substr(n.size() - 4) == ".bvh") names.push_back(n);
    }
    closedir(dir);
    std::sort(names.begin(), names.end());
    std::map<std::string, std::vector<std::string>> captions;
    const std::string listed = o.folder + "/captions.jsonl";
    struct stat st;
    if (stat(listed.c_str(), &st) == 0) {
      auto entries = ReadManifest(listed);
      if (!entries.ok()) return entries.status();
      for (const ManifestEntry& e : *entries) captions[e.file] = e.captions;
    }
    for (const std::string& n : names) {
      std::vector<std::string> clip_captions = captions[n];
      std::ifstream beside(o.folder + "/" + n.substr(0, n.size() - 4) + ".txt");
      for (std::string line; std::getline(beside, line);) {
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        if (!line.empty()) clip_captions.push_back(line);
      }
      out.push_back({o.folder + "/" + n, n, "unknown", "unknown", "train", "", clip_captions});
    }
    if (out.empty()) return Status::Error(o.folder + ": no .bvh file in the folder");
  }
  return out;
}

std::string CacheKey(const std::vector<Selected>& clips, const tokenizer::DataConfig& d) {
  std::ostringstream out;
  out.precision(17);
  out << "v" << kCacheVersion << " fps " << d.fps << " ch " << d.contact_height << " cs "
      << d.contact_speed << " min " << d.min_frames << " travel " << d.root_travel;
  if (d.reference != tokenizer::DataConfig().reference) out << " reference " << d.reference;
  out << "\n";
  for (const Selected& c : clips) {
    out << c.file << '|' << c.split << '|' << c.species << '|' << c.family << '|' << c.skeleton
        << '|' << FileStamp(c.path) << '|' << Join(c.captions);
    const std::string overrides = pipeline::DescriptionOverridesFor(c.path);
    if (!overrides.empty()) out << '|' << overrides << '@' << FileStamp(overrides);
    out << "\n";
  }
  const std::string s = out.str();
  return tokenizer::HexDigest(s.data(), s.size());
}

Status WriteCache(const std::string& path, const std::string& key, const Corpus& corpus) {
  auto writer = tokenizer::Hdf5Writer::Create(path);
  if (!writer.ok()) return writer.status();
  tokenizer::Hdf5Writer& w = **writer;
  Status s = w.WriteString("", "format", "anyrig-corpus-cache");
  if (s.ok()) s = w.WriteInt("", "format_version", kCacheVersion);
  if (s.ok()) s = w.WriteString("", "key", key);
  for (size_t i = 0; i < corpus.rigs.size() && s.ok(); ++i) {
    const CorpusRig& r = corpus.rigs[i];
    const std::string g = "rigs/" + std::to_string(i);
    const int J = r.skeleton.num_joints();
    std::vector<int> parents(r.skeleton.parents.begin(), r.skeleton.parents.end());
    std::vector<double> offsets;
    std::vector<uint8_t> animated;
    for (int j = 0; j < J; ++j) {
      for (int a = 0; a < 3; ++a) offsets.push_back(r.skeleton.offsets[j][a]);
      animated.push_back(r.animated[j] ? 1 : 0);
    }
    s = w.WriteTensor(g + "/parents", torch::tensor(parents, torch::kInt));
    if (s.ok()) s = w.WriteTensor(g + "/offsets", torch::tensor(offsets, torch::kDouble).view({J, 3}));
    std::vector<double> ends;  // [E, 4]: parent, offset
    for (const EndSite& e : r.skeleton.end_sites) ends.insert(ends.end(), {double(e.parent), e.offset.x(), e.offset.y(), e.offset.z()});
    if (s.ok()) {
      s = w.WriteTensor(g + "/end_sites", torch::tensor(ends, torch::kDouble)
                                              .view({static_cast<int64_t>(r.skeleton.end_sites.size()), 4}));
    }
    if (s.ok()) s = w.WriteTensor(g + "/animated", torch::tensor(std::vector<int>(animated.begin(), animated.end()), torch::kInt));
    if (s.ok()) {
      s = w.WriteTensor(g + "/text", torch::from_blob(const_cast<float*>(r.text.data()),
                                                      {J, static_cast<int64_t>(r.text.size() / J)}));
    }
    if (s.ok()) s = w.WriteString(g, "key", r.key);
    if (s.ok()) s = w.WriteString(g, "name", r.name);
    if (s.ok()) s = w.WriteString(g, "species", r.species);
    if (s.ok()) s = w.WriteString(g, "family", r.family);
    if (s.ok()) s = w.WriteString(g, "names", Join(r.skeleton.names));
    if (s.ok()) s = w.WriteString(g, "descriptions", Join(r.descriptions));
    if (s.ok()) s = w.WriteDouble(g, "height", r.height);
    if (s.ok()) s = w.WriteDouble(g, "cm_per_unit", r.cm_per_unit.value_or(-1.0));
  }
  for (size_t i = 0; i < corpus.clips.size() && s.ok(); ++i) {
    const CorpusClip& c = corpus.clips[i];
    const std::string g = "clips/" + std::to_string(i);
    s = w.WriteTensor(g + "/features", c.features);
    if (s.ok()) s = w.WriteString(g, "file", c.file);
    if (s.ok()) s = w.WriteString(g, "species", c.species);
    if (s.ok()) s = w.WriteString(g, "family", c.family);
    if (s.ok()) s = w.WriteString(g, "split", c.split);
    if (s.ok()) s = w.WriteString(g, "captions", Join(c.captions));
    if (s.ok()) s = w.WriteInt(g, "rig", c.rig);
    if (s.ok()) s = w.WriteDouble(g, "source_fps", c.source_fps);
  }
  if (s.ok()) s = w.WriteString("", "skipped", Join(corpus.skipped));
  if (!s.ok()) return s;
  return w.Commit();
}

// The cached corpus, or an error (missing, other key, damaged): then it is rebuilt.
Result<Corpus> ReadCache(const std::string& path, const std::string& key) {
  auto reader = tokenizer::Hdf5Reader::Open(path);
  if (!reader.ok()) return reader.status();
  const tokenizer::Hdf5Reader& r = **reader;
  auto k = r.ReadString("", "key");
  if (!k.ok() || *k != key) return Status::Error(path + ": cache of other data");
  Corpus corpus;
  for (size_t i = 0;; ++i) {
    const std::string g = "rigs/" + std::to_string(i);
    if (!r.HasObject(g)) break;
    CorpusRig rig;
    auto parents = r.ReadTensor(g + "/parents");
    auto offsets = r.ReadTensor(g + "/offsets");
    auto animated = r.ReadTensor(g + "/animated");
    auto ends = r.ReadTensor(g + "/end_sites");
    auto text = r.ReadTensor(g + "/text");
    auto names = r.ReadString(g, "names");
    auto desc = r.ReadString(g, "descriptions");
    if (!parents.ok() || !offsets.ok() || !animated.ok() || !ends.ok() || !text.ok() || !names.ok() ||
        !desc.ok() || ends->dim() != 2 || ends->size(1) != 4) {
      return Status::Error(path + ": damaged rig " + std::to_string(i));
    }
    rig.key = r.ReadString(g, "key").value();
    rig.name = r.ReadString(g, "name").value();
    rig.species = r.ReadString(g, "species").value();
    rig.family = r.ReadString(g, "family").value();
    rig.height = r.ReadDouble(g, "height").value();
    const double cm = r.ReadDouble(g, "cm_per_unit").value();
    if (cm > 0) rig.cm_per_unit = cm;
    rig.skeleton.names = Split(*names);
    rig.descriptions = Split(*desc);
    const int J = static_cast<int>(parents->size(0));
    for (int j = 0; j < J; ++j) {
      rig.skeleton.parents.push_back(parents->index({j}).item<int>());
      const torch::Tensor o = offsets->index({j});
      rig.skeleton.offsets.emplace_back(o[0].item<double>(), o[1].item<double>(), o[2].item<double>());
      rig.animated.push_back(animated->index({j}).item<int>() != 0);
      std::vector<Channel> ch;
      if (rig.animated[j] || j == 0) ch = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
      ch.insert(ch.end(), {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
      rig.skeleton.channels.push_back(ch);
    }
    for (int64_t e = 0; e < ends->size(0); ++e) {
      const int parent = static_cast<int>((*ends)[e][0].item<double>());
      if (parent < 0 || parent >= J) return Status::Error(path + ": damaged rig " + std::to_string(i));
      rig.skeleton.end_sites.push_back(
          {parent, Eigen::Vector3d((*ends)[e][1].item<double>(), (*ends)[e][2].item<double>(),
                                   (*ends)[e][3].item<double>())});
    }
    const torch::Tensor t = text->contiguous();
    rig.text.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    if (static_cast<int>(rig.skeleton.names.size()) != J || static_cast<int>(rig.descriptions.size()) != J) {
      return Status::Error(path + ": damaged rig " + std::to_string(i));
    }
    corpus.rigs.push_back(std::move(rig));
  }
  for (size_t i = 0;; ++i) {
    const std::string g = "clips/" + std::to_string(i);
    if (!r.HasObject(g)) break;
    CorpusClip c;
    auto f = r.ReadTensor(g + "/features");
    if (!f.ok()) return f.status();
    c.features = *f;
    c.file = r.ReadString(g, "file").value();
    c.species = r.ReadString(g, "species").value();
    c.family = r.ReadString(g, "family").value();
    c.split = r.ReadString(g, "split").value();
    c.captions = Split(r.ReadString(g, "captions").value());
    c.rig = static_cast<int>(r.ReadInt(g, "rig").value());
    c.source_fps = r.ReadDouble(g, "source_fps").value();
    if (c.rig < 0 || c.rig >= static_cast<int>(corpus.rigs.size())) {
      return Status::Error(path + ": damaged clip " + std::to_string(i));
    }
    corpus.clips.push_back(std::move(c));
  }
  auto skipped = r.ReadString("", "skipped");
  if (skipped.ok()) corpus.skipped = Split(*skipped);
  if (corpus.clips.empty()) return Status::Error(path + ": empty cache");
  return corpus;
}

}  // namespace

std::string DefaultManifest() { return std::string(ANYRIG_SHARED_DIR) + "/data/manifest.jsonl"; }

namespace {

// The standing pose of each manifest skeleton (a rig shared by many clips), from frames of its
// training clips pooled: one reference, so one canonical rig, for every clip of it, as a pinned
// profile did. Up to 40 frames of each clip; clips whose joints differ from the first's are left
// out of the pool. Rigs without training clips get none (each clip derives its own).
Result<std::map<std::string, RigProfile>> PooledStandingProfiles(
    const std::vector<Selected>& selected, const std::vector<RigProfile>& profiles, double fps) {
  struct Pool {
    Skeleton skeleton;
    RigProfile profile;
    Motion motion;
  };
  std::map<std::string, Pool> pools;
  for (const Selected& c : selected) {
    if (c.split != "train" || c.skeleton.empty()) continue;
    auto bvh = ReadBvhFile(c.path);
    if (!bvh.ok()) return bvh.status();
    if (bvh->motion.num_frames < 2) continue;
    auto resampled = ResampleMotion(bvh->motion, fps);
    if (!resampled.ok()) return resampled.status().WithPrefix(c.path);
    auto [it, added] = pools.try_emplace(c.skeleton);
    Pool& pool = it->second;
    if (added) {
      pool.skeleton = bvh->skeleton;
      pool.profile =
          StandingIntake(pipeline::ChooseRigProfile(profiles, bvh->skeleton, c.skeleton));
      pool.motion.fps = fps;
      pool.motion.num_joints = bvh->skeleton.num_joints();
    } else if (bvh->skeleton.names != pool.skeleton.names) {
      continue;
    }
    const int count = std::min(resampled->num_frames, 40);
    for (int k = 0; k < count; ++k) {
      const int t = count == 1 ? 0 : k * (resampled->num_frames - 1) / (count - 1);
      for (int j = 0; j < pool.motion.num_joints; ++j) {
        pool.motion.rotations.push_back(resampled->rotation(t, j));
        pool.motion.translations.push_back(resampled->translation(t, j));
      }
      ++pool.motion.num_frames;
    }
  }
  std::map<std::string, RigProfile> out;
  for (auto& [name, pool] : pools) {
    auto m = FindMotionRoot(pool.skeleton, pool.motion, pool.profile.motion_root);
    if (!m.ok()) return m.status().WithPrefix("skeleton " + name);
    const StandingPose standing = DeriveStandingPose(pool.skeleton, pool.motion, *m, pool.profile.up);
    RigProfile profile = pool.profile;
    profile.up = standing.up;
    profile.reference_pose =
        PinPose(pool.skeleton, standing.pose, EulerOrder{2, 0, 1}, name + ": " + standing.note);
    profile.reference_pose.derived_standing = true;
    out[name] = profile;
  }
  return out;
}

}  // namespace

Result<Corpus> LoadCorpus(const CorpusOptions& options, const tokenizer::DataConfig& data,
                          text::SentenceEncoder* encoder) {
  auto selected = SelectClips(options);
  if (!selected.ok()) return selected.status();
  const std::string key = CacheKey(*selected, data);
  if (!options.cache.empty()) {
    auto cached = ReadCache(options.cache, key);
    if (cached.ok()) {
      std::map<std::string, std::string> paths;
      for (const Selected& c : *selected) paths[c.file] = c.path;
      for (CorpusClip& c : cached->clips) c.path = paths[c.file];
      if (options.verbose) {
        std::cerr << "corpus: " << cached->clips.size() << " clips, " << cached->rigs.size()
                  << " rigs from the cache " << options.cache << "\n";
      }
      return cached;
    }
  }
  auto profiles = LoadRigProfiles(options.profiles_dir.empty() ? pipeline::DefaultProfilesDir()
                                                               : options.profiles_dir);
  if (!profiles.ok()) return profiles.status();
  const bool standing = data.reference == "standing";
  std::map<std::string, RigProfile> pooled;
  if (standing) {
    auto made = PooledStandingProfiles(*selected, *profiles, data.fps);
    if (!made.ok()) return made.status();
    pooled = std::move(made).value();
  }
  FeatureOptions feature_options;
  feature_options.contact_height = data.contact_height;
  feature_options.contact_speed = data.contact_speed;
  Corpus corpus;
  std::map<std::string, int> rig_index;
  size_t done = 0;
  for (const Selected& c : *selected) {
    ++done;
    if (options.verbose && (done % 50 == 0 || done == selected->size())) {
      std::cerr << "\rcorpus: " << done << "/" << selected->size() << " clips" << std::flush;
    }
    auto bvh = ReadBvhFile(c.path);
    if (!bvh.ok()) return bvh.status();
    if (bvh->motion.num_frames < 2) {
      corpus.skipped.push_back(c.file + ": fewer than 2 frames");
      continue;
    }
    auto resampled = ResampleMotion(bvh->motion, data.fps);
    if (!resampled.ok()) return resampled.status().WithPrefix(c.path);
    if (resampled->num_frames < data.min_frames) {
      corpus.skipped.push_back(c.file + ": " + std::to_string(resampled->num_frames) +
                               " frames at the model fps, under data.min_frames");
      continue;
    }
    RigProfile profile = pipeline::ChooseRigProfile(*profiles, bvh->skeleton, c.skeleton);
    if (standing) {
      auto it = pooled.find(c.skeleton);
      profile = it != pooled.end() && it->second.reference_pose.rotations_deg.size() ==
                                          static_cast<size_t>(bvh->skeleton.num_joints())
                    ? it->second
                    : StandingIntake(profile);
    }
    auto clip = EncodeClip(bvh->skeleton, *resampled, profile, c.path, feature_options);
    if (!clip.ok()) return clip.status();
    if (data.root_travel && c.family != "human" &&
        IsInPlaceLocomotion(clip->rig.skeleton, clip->canonical)) {
      clip->canonical = AddRootTravel(clip->rig.skeleton, clip->canonical);
      FeatureExtractor extractor(feature_options);
      Status s = extractor.Extract(clip->rig.skeleton, clip->canonical, &clip->features);
      if (!s.ok()) return s.WithPrefix(c.path);
      ++corpus.travelled;
    }
    const std::string rkey = pipeline::RigKey(clip->rig.skeleton);
    auto found = rig_index.find(rkey);
    int ri;
    if (found == rig_index.end()) {
      auto rig = pipeline::PrepareRig(clip->rig, c.skeleton.empty() ? profile.name : c.skeleton,
                                      c.family, encoder, pipeline::DescriptionOverridesFor(c.path));
      if (!rig.ok()) return rig.status();
      rig->species = c.species;
      ri = static_cast<int>(corpus.rigs.size());
      rig_index[rkey] = ri;
      corpus.rigs.push_back(std::move(rig).value());
    } else {
      ri = found->second;
    }
    CorpusRig& rig = corpus.rigs[ri];
    for (int j = 1; j < rig.skeleton.num_joints(); ++j) {
      if (clip->rig.skeleton.HasPositionChannels(j)) rig.animated[j] = true;
    }
    const DynamicFeatures& f = clip->features;
    std::vector<float> values(f.values.begin(), f.values.end());
    CorpusClip out;
    out.file = c.file;
    out.path = c.path;
    out.species = c.species;
    out.family = c.family;
    out.split = c.split;
    out.captions = c.captions;
    out.rig = ri;
    out.source_fps = bvh->motion.fps;
    out.features = torch::tensor(values).view({f.num_frames, f.num_joints, kDynamicFeatureDim});
    corpus.clips.push_back(std::move(out));
  }
  if (options.verbose) {
    std::cerr << "\ncorpus: " << corpus.travelled
              << " in-place creature loops given root travel from their stance feet\n";
  }
  if (corpus.clips.empty()) return Status::Error("no usable clip (all too short or empty)");
  if (!options.cache.empty()) {
    Status s = WriteCache(options.cache, key, corpus);
    if (!s.ok()) std::cerr << "corpus: cache not written: " << s.message() << "\n";
  }
  return corpus;
}

Result<FeatureStats> ComputeCorpusStats(const Corpus& corpus, const std::vector<int>& clip_indices) {
  FeatureStatsAccumulator acc;
  std::vector<bool> rig_added(corpus.rigs.size(), false);
  for (int i : clip_indices) {
    const CorpusClip& c = corpus.clips.at(i);
    const CorpusRig& rig = corpus.rigs[c.rig];
    DynamicFeatures f;
    const torch::Tensor t = c.features.contiguous();
    f.Reset(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), kDynamicFeatureDim, 20.0);
    const float* p = t.data_ptr<float>();
    std::copy(p, p + t.numel(), f.values.begin());
    // t counts where this clip's rig carries it (zero in clips that do not move it)
    Status s = acc.AddClip(f, rig.animated);
    if (!s.ok()) return s.WithPrefix(c.file);
    if (!rig_added[c.rig]) {
      acc.AddRig(ComputeStaticFeatures(rig.skeleton));
      rig_added[c.rig] = true;
    }
  }
  return acc.Finish();
}

Result<Motion> FeaturesToMotion(const CorpusRig& rig, const torch::Tensor& frames, double fps) {
  const torch::Tensor f = frames.to(torch::kFloat).contiguous();
  DynamicFeatures in;
  in.Reset(static_cast<int>(f.size(0)), static_cast<int>(f.size(1)), kDynamicFeatureDim, fps);
  std::copy(f.data_ptr<float>(), f.data_ptr<float>() + in.values.size(), in.values.begin());
  auto motion = OutputToMotion(rig.skeleton, DynamicToOutput(in));
  if (!motion.ok()) return motion.status().WithPrefix(rig.name);
  motion->fps = fps;
  return motion;
}

Result<torch::Tensor> MirroredFeatures(const CorpusRig& rig, const std::vector<int>& partners,
                                       const torch::Tensor& features, double fps,
                                       const FeatureOptions& options) {
  auto motion = FeaturesToMotion(rig, features, fps);
  if (!motion.ok()) return motion.status();
  const Motion mirrored = MirrorMotion(rig.skeleton, *motion, partners);
  DynamicFeatures out;
  Status s = FeatureExtractor(options).Extract(rig.skeleton, mirrored, &out);
  if (!s.ok()) return s.WithPrefix(rig.name + " mirrored");
  if (static_cast<int64_t>(out.values.size()) != features.numel()) {
    return Status::Error(rig.name + ": mirrored features of another shape");
  }
  return torch::from_blob(out.values.data(), features.sizes(), torch::kFloat).clone();
}

}  // namespace anyrig::train
