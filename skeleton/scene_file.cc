#include "skeleton/scene_file.h"

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <Eigen/Dense>

#include "skeleton/kinematics.h"

namespace anyrig {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Extension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return Lower(path.substr(dot));
}

Eigen::Matrix4d ToEigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d out;
  out << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3, m.d4;
  return out;
}

// The rotation closest to a transform's 3x3 part (scale and shear taken out).
Eigen::Matrix3d RotationOf(const Eigen::Matrix4d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) = -u.col(2);
    r = u * svd.matrixV().transpose();
  }
  return r;
}

std::string JointName(const aiNode* n) {
  std::string s = n->mName.C_Str();
  for (char& c : s) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == '{' || c == '}') c = '_';
  }
  return s.empty() ? "joint" : s;
}

std::string ClipName(const aiAnimation* a, int index) {
  std::string s = a->mName.C_Str();
  const size_t bar = s.find_last_of('|');
  if (bar != std::string::npos) s = s.substr(bar + 1);
  return s.empty() ? "clip" + std::to_string(index) : s;
}

// The armature: joints in depth-first order with their bind-pose world transforms.
struct Armature {
  std::vector<const aiNode*> nodes;
  std::vector<int> parents;
  std::vector<Eigen::Matrix4d> bind;  // world
  std::vector<Eigen::Matrix3d> bind_rotation;
  std::vector<std::pair<int, Eigen::Vector3d>> end_sites;  // parent joint, world bind position
};

Eigen::Matrix4d DefaultGlobal(const aiNode* n) {
  Eigen::Matrix4d g = ToEigen(n->mTransformation);
  for (const aiNode* p = n->mParent; p != nullptr; p = p->mParent) g = ToEigen(p->mTransformation) * g;
  return g;
}

void CollectMeshNodes(const aiNode* n, std::map<unsigned, const aiNode*>* out) {
  for (unsigned i = 0; i < n->mNumMeshes; ++i) out->emplace(n->mMeshes[i], n);
  for (unsigned i = 0; i < n->mNumChildren; ++i) CollectMeshNodes(n->mChildren[i], out);
}

bool IsAncestorOrSelf(const aiNode* a, const aiNode* n) {
  for (; n != nullptr; n = n->mParent) {
    if (n == a) return true;
  }
  return false;
}

Result<Armature> FindArmature(const aiScene* scene, const std::string& path) {
  std::map<unsigned, const aiNode*> mesh_nodes;
  CollectMeshNodes(scene->mRootNode, &mesh_nodes);
  // Bones of the skins, with their bind-pose world transforms.
  std::map<std::string, Eigen::Matrix4d> skin_bind;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const auto owner = mesh_nodes.find(m);
    const Eigen::Matrix4d mesh_world =
        owner == mesh_nodes.end() ? Eigen::Matrix4d::Identity() : DefaultGlobal(owner->second);
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      const aiBone* bone = mesh->mBones[b];
      skin_bind.emplace(bone->mName.C_Str(), mesh_world * ToEigen(bone->mOffsetMatrix).inverse());
    }
  }
  std::set<const aiNode*> wanted;
  for (const auto& [name, bind] : skin_bind) {
    if (const aiNode* n = scene->mRootNode->FindNode(name.c_str())) wanted.insert(n);
  }
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const aiAnimation* anim = scene->mAnimations[a];
    for (unsigned c = 0; c < anim->mNumChannels; ++c) {
      if (const aiNode* n = scene->mRootNode->FindNode(anim->mChannels[c]->mNodeName)) wanted.insert(n);
    }
  }
  wanted.erase(scene->mRootNode);
  if (wanted.empty()) {
    return Status::Error(path + ": no armature (its meshes have no bones and no node is animated)");
  }
  // The root joint: the lowest common ancestor of every bone and animated node.
  const aiNode* root = *wanted.begin();
  for (const aiNode* n : wanted) {
    while (!IsAncestorOrSelf(root, n)) root = root->mParent;
  }
  if (root == scene->mRootNode) {
    // several armatures, or bones straight under the scene: the scene root is the joint root
  }
  Armature out;
  std::set<const aiNode*> keep;  // joints: wanted nodes and the nodes between them and the root
  for (const aiNode* n : wanted) {
    for (const aiNode* p = n; p != nullptr && !keep.count(p); p = p->mParent) {
      keep.insert(p);
      if (p == root) break;
    }
  }
  std::vector<std::pair<const aiNode*, int>> stack = {{root, -1}};
  while (!stack.empty()) {
    const auto [n, parent] = stack.back();
    stack.pop_back();
    const int j = static_cast<int>(out.nodes.size());
    out.nodes.push_back(n);
    out.parents.push_back(parent);
    const auto skin = skin_bind.find(n->mName.C_Str());
    Eigen::Matrix4d bind;
    if (skin != skin_bind.end()) {
      bind = skin->second;
    } else if (parent < 0) {
      bind = DefaultGlobal(n);
    } else {
      bind = out.bind[parent] * ToEigen(n->mTransformation);
    }
    out.bind.push_back(bind);
    out.bind_rotation.push_back(RotationOf(bind));
    bool has_joint_child = false;
    for (unsigned i = 0; i < n->mNumChildren; ++i) has_joint_child = has_joint_child || keep.count(n->mChildren[i]);
    for (unsigned i = n->mNumChildren; i-- > 0;) {
      const aiNode* child = n->mChildren[i];
      if (keep.count(child)) {
        stack.push_back({child, j});
      } else if (!has_joint_child && child->mNumChildren == 0 && child->mNumMeshes == 0) {
        const Eigen::Vector3d at = (bind * ToEigen(child->mTransformation)).block<3, 1>(0, 3);
        out.end_sites.push_back({j, at});
      }
    }
  }
  return out;
}

Skeleton BindSkeleton(const Armature& a) {
  Skeleton s;
  std::set<std::string> used;
  for (size_t j = 0; j < a.nodes.size(); ++j) {
    std::string name = JointName(a.nodes[j]);
    for (int k = 2; used.count(name); ++k) name = JointName(a.nodes[j]) + "_" + std::to_string(k);
    used.insert(name);
    s.names.push_back(name);
    s.parents.push_back(a.parents[j]);
    const Eigen::Vector3d here = a.bind[j].block<3, 1>(0, 3);
    s.offsets.push_back(a.parents[j] < 0 ? here : Eigen::Vector3d(here - a.bind[a.parents[j]].block<3, 1>(0, 3)));
    if (j == 0) {
      s.channels.push_back({Channel::kXposition, Channel::kYposition, Channel::kZposition,
                            Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    } else {
      s.channels.push_back({Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    }
  }
  for (const auto& [parent, at] : a.end_sites) {
    EndSite e;
    e.parent = parent;
    e.offset = at - a.bind[parent].block<3, 1>(0, 3);
    s.end_sites.push_back(e);
  }
  return s;
}

// The key rate of a clip: the median interval between rotation keys, in seconds, as a rate
// rounded to a whole number when it is within 1 % of one; 0 when there are too few keys.
double KeyRate(const aiAnimation* anim) {
  const double tps = anim->mTicksPerSecond > 0 ? anim->mTicksPerSecond : 25.0;
  std::vector<double> gaps;
  for (unsigned c = 0; c < anim->mNumChannels; ++c) {
    const aiNodeAnim* ch = anim->mChannels[c];
    for (unsigned k = 1; k < ch->mNumRotationKeys; ++k) {
      const double gap = (ch->mRotationKeys[k].mTime - ch->mRotationKeys[k - 1].mTime) / tps;
      if (gap > 1e-6) gaps.push_back(gap);
    }
  }
  if (gaps.empty()) return 0;
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const double rate = 1.0 / gaps[gaps.size() / 2];
  const double whole = std::round(rate);
  return std::abs(rate - whole) < 0.01 * rate ? whole : rate;
}

// The keys around tick `t` and how far between them it lies (clamped at both ends).
template <typename Key>
std::pair<const Key*, const Key*> Around(const Key* keys, unsigned n, double t, double* u) {
  size_t k = 0;
  while (k + 1 < n && keys[k + 1].mTime <= t) ++k;
  const Key& a = keys[k];
  const Key& b = keys[std::min<size_t>(k + 1, n - 1)];
  *u = b.mTime > a.mTime ? std::clamp((t - a.mTime) / (b.mTime - a.mTime), 0.0, 1.0) : 0.0;
  return {&a, &b};
}

Eigen::Vector3d LerpKeys(const aiVectorKey* keys, unsigned n, double t) {
  double u = 0;
  const auto [a, b] = Around(keys, n, t, &u);
  return (1 - u) * Eigen::Vector3d(a->mValue.x, a->mValue.y, a->mValue.z) +
         u * Eigen::Vector3d(b->mValue.x, b->mValue.y, b->mValue.z);
}

// A channel's local transform at tick `t` (keys interpolated; before the first key the first).
Eigen::Matrix4d SampleChannel(const aiNodeAnim* ch, double t, const Eigen::Matrix4d& fallback) {
  // the fallback's parts where the channel has no keys of a kind
  Eigen::Vector3d position = fallback.block<3, 1>(0, 3);
  Eigen::Vector3d scale(fallback.block<3, 1>(0, 0).norm(), fallback.block<3, 1>(0, 1).norm(),
                        fallback.block<3, 1>(0, 2).norm());
  Eigen::Quaterniond rotation(RotationOf(fallback));
  if (ch->mNumPositionKeys > 0) position = LerpKeys(ch->mPositionKeys, ch->mNumPositionKeys, t);
  if (ch->mNumRotationKeys > 0) {
    double u = 0;
    const auto [a, b] = Around(ch->mRotationKeys, ch->mNumRotationKeys, t, &u);
    const Eigen::Quaterniond qa(a->mValue.w, a->mValue.x, a->mValue.y, a->mValue.z);
    const Eigen::Quaterniond qb(b->mValue.w, b->mValue.x, b->mValue.y, b->mValue.z);
    rotation = qa.normalized().slerp(u, qb.normalized());
  }
  if (ch->mNumScalingKeys > 0) scale = LerpKeys(ch->mScalingKeys, ch->mNumScalingKeys, t);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation.toRotationMatrix() * scale.asDiagonal();
  m.block<3, 1>(0, 3) = position;
  return m;
}

// World transforms of every node at tick `t` of `anim`.
void Globals(const aiNode* n, const Eigen::Matrix4d& parent, double t,
             const std::map<const aiNode*, const aiNodeAnim*>& channels,
             std::map<const aiNode*, Eigen::Matrix4d>* out) {
  const Eigen::Matrix4d local = ToEigen(n->mTransformation);
  const auto ch = channels.find(n);
  const Eigen::Matrix4d g = parent * (ch == channels.end() ? local : SampleChannel(ch->second, t, local));
  (*out)[n] = g;
  for (unsigned i = 0; i < n->mNumChildren; ++i) Globals(n->mChildren[i], g, t, channels, out);
}

struct Loaded {
  std::unique_ptr<Assimp::Importer> importer;
  const aiScene* scene = nullptr;
};

Result<Loaded> Load(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) return Status::Error(path + ": cannot open (no such file)");
  if (st.st_size == 0) return Status::Error(path + ": empty file");
  if (!IsSceneFile(path)) {
    return Status::Error(path + ": not a character file (.glb, .gltf, .fbx or .dae)");
  }
  Loaded l;
  l.importer = std::make_unique<Assimp::Importer>();
  l.scene = l.importer->ReadFile(path, 0);
  if (l.scene == nullptr || l.scene->mRootNode == nullptr) {
    return Status::Error(path + ": cannot read: " + l.importer->GetErrorString());
  }
  return l;
}

std::optional<double> CmPerUnit(const aiScene* scene, const std::string& path) {
  const std::string ext = Extension(path);
  if (ext == ".glb" || ext == ".gltf") return 100.0;
  float f = 0;
  if (scene->mMetaData != nullptr && scene->mMetaData->Get("UnitScaleFactor", f) && f > 0) return f;
  return std::nullopt;
}

std::string UpNote(const aiScene* scene, const std::string& path) {
  std::ostringstream note;
  const std::string ext = Extension(path);
  if (ext == ".glb" || ext == ".gltf") {
    note << "glTF: Y up, metres";
  } else {
    int up = -1, sign = 1;
    double unit = 0;
    if (scene->mMetaData != nullptr) {
      scene->mMetaData->Get("UpAxis", up);
      scene->mMetaData->Get("UpAxisSign", sign);
      float f = 0;
      if (scene->mMetaData->Get("UnitScaleFactor", f)) unit = f;
    }
    if (up >= 0 && up <= 2) note << "up " << (sign < 0 ? "-" : "+") << "XYZ"[up];
    if (unit > 0) note << (up >= 0 ? ", " : "") << unit << " cm per unit";
    if (note.str().empty()) note << "axes and unit not stated";
  }
  return note.str();
}

// A character file opened: the scene, its armature and the armature as a BVH rig.
struct Opened {
  Loaded loaded;
  Armature armature;
  Skeleton skeleton;
};

Result<Opened> Open(const std::string& path) {
  auto loaded = Load(path);
  if (!loaded.ok()) return loaded.status();
  auto armature = FindArmature(loaded->scene, path);
  if (!armature.ok()) return armature.status();
  Opened o{std::move(loaded).value(), std::move(armature).value(), Skeleton{}};
  o.skeleton = BindSkeleton(o.armature);
  Status valid = o.skeleton.Validate();
  if (!valid.ok()) return valid.WithPrefix(path);
  return o;
}

}  // namespace

bool IsSceneFile(const std::string& path) {
  const std::string ext = Extension(path);
  return ext == ".glb" || ext == ".gltf" || ext == ".fbx" || ext == ".dae";
}

bool IsGlbFile(const std::string& path) { return Extension(path) == ".glb"; }

Result<SceneFile> ReadSceneFile(const std::string& path) {
  auto opened = Open(path);
  if (!opened.ok()) return opened.status();
  const aiScene* scene = opened->loaded.scene;
  SceneFile out;
  out.skeleton = opened->skeleton;
  out.meshes = static_cast<int>(scene->mNumMeshes);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) out.skinned_meshes += scene->mMeshes[m]->mNumBones > 0;
  out.materials = static_cast<int>(scene->mNumMaterials);
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const aiAnimation* anim = scene->mAnimations[a];
    const double tps = anim->mTicksPerSecond > 0 ? anim->mTicksPerSecond : 25.0;
    out.clips.push_back({ClipName(anim, static_cast<int>(a)), anim->mDuration / tps, KeyRate(anim)});
  }
  out.cm_per_unit = CmPerUnit(scene, path);
  out.up_note = UpNote(scene, path);
  return out;
}

Result<BvhFile> ReadMotionFile(const std::string& path, const std::string& clip, std::string* chosen,
                               double fps) {
  if (!IsSceneFile(path)) {
    if (!clip.empty()) return Status::Error(path + ": --clip names a clip of a character file (.glb, .gltf, .fbx, .dae)");
    return ReadBvhFile(path);
  }
  auto opened = Open(path);
  if (!opened.ok()) return opened.status();
  const aiScene* scene = opened->loaded.scene;
  BvhFile out;
  out.skeleton = opened->skeleton;
  if (scene->mNumAnimations == 0) {
    if (!clip.empty()) return Status::Error(path + ": has no animation clips (asked for '" + clip + "')");
    if (chosen != nullptr) *chosen = path + ": no animation clips: the rig in its bind pose";
    out.motion = Motion::RestPose(out.skeleton, 0, fps > 0 ? fps : 30);
    return out;
  }
  int index = clip.empty() ? 0 : -1;
  std::string names;
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const std::string name = ClipName(scene->mAnimations[a], static_cast<int>(a));
    names += (names.empty() ? "" : ", ") + name;
    if (index < 0 && (name == clip || clip == scene->mAnimations[a]->mName.C_Str())) index = static_cast<int>(a);
  }
  if (index < 0) return Status::Error(path + ": no clip named '" + clip + "' (clips: " + names + ")");
  const aiAnimation* anim = scene->mAnimations[index];
  const double tps = anim->mTicksPerSecond > 0 ? anim->mTicksPerSecond : 25.0;
  const double seconds = anim->mDuration / tps;
  const double key_fps = KeyRate(anim);
  const double rate = fps > 0 ? fps : (key_fps > 0 ? key_fps : 30.0);
  const int frames = std::max(1, static_cast<int>(std::floor(seconds * rate + 1e-6)) + 1);
  if (chosen != nullptr) {
    std::ostringstream line;
    line << path << ": clip '" << ClipName(anim, index) << "' (" << frames << " frames at " << rate
         << " fps; clips: " << names << ")";
    *chosen = line.str();
  }
  std::map<const aiNode*, const aiNodeAnim*> channels;
  for (unsigned c = 0; c < anim->mNumChannels; ++c) {
    if (const aiNode* n = scene->mRootNode->FindNode(anim->mChannels[c]->mNodeName)) channels[n] = anim->mChannels[c];
  }
  const Armature& a = opened->armature;
  Skeleton& s = out.skeleton;
  const int J = s.num_joints();
  Motion m;
  m.fps = rate;
  m.num_frames = frames;
  m.num_joints = J;
  m.rotations.resize(static_cast<size_t>(frames) * J);
  m.translations.resize(static_cast<size_t>(frames) * J);
  std::vector<bool> moves(J, false);
  double extent = 0;
  for (int j = 0; j < J; ++j) extent = std::max(extent, s.offsets[j].norm());
  std::map<const aiNode*, Eigen::Matrix4d> g;
  std::vector<Eigen::Matrix3d> world(J);
  for (int t = 0; t < frames; ++t) {
    const double tick = std::min(anim->mDuration, t / rate * tps);
    Globals(scene->mRootNode, Eigen::Matrix4d::Identity(), tick, channels, &g);
    for (int j = 0; j < J; ++j) {
      const Eigen::Matrix4d& gj = g.at(a.nodes[j]);
      world[j] = RotationOf(gj) * a.bind_rotation[j].transpose();
      const int p = a.parents[j];
      const Eigen::Matrix3d local = p < 0 ? world[j] : Eigen::Matrix3d(world[p].transpose() * world[j]);
      m.rotation(t, j) = Eigen::Quaterniond(local).normalized();
      const Eigen::Vector3d at = gj.block<3, 1>(0, 3);
      const Eigen::Vector3d tr = p < 0 ? at : Eigen::Vector3d(world[p].transpose() * (at - g.at(a.nodes[p]).block<3, 1>(0, 3)));
      m.translation(t, j) = tr;
      if (j > 0 && (tr - s.offsets[j]).norm() > 1e-6 * std::max(extent, 1e-9)) moves[j] = true;
    }
  }
  for (int j = 1; j < J; ++j) {
    if (!moves[j]) {
      for (int t = 0; t < frames; ++t) m.translation(t, j) = s.offsets[j];
      continue;
    }
    s.channels[j].insert(s.channels[j].begin(), {Channel::kXposition, Channel::kYposition, Channel::kZposition});
  }
  out.motion = std::move(m);
  return out;
}

Result<std::vector<NodeTrack>> SceneNodeTracks(const std::string& path, const Motion& motion) {
  auto opened = Open(path);
  if (!opened.ok()) return opened.status();
  const Armature& a = opened->armature;
  const Skeleton& s = opened->skeleton;
  const int J = s.num_joints();
  if (motion.num_joints != J || motion.num_frames < 1) {
    return Status::Error(path + ": the motion (" + std::to_string(motion.num_joints) +
                         " joints) does not fit its armature (" + std::to_string(J) + " joints)");
  }
  std::map<const aiNode*, int> joint_of;
  for (int j = 0; j < J; ++j) joint_of[a.nodes[j]] = j;
  const WorldMotion w = ForwardKinematics(s, motion);
  std::vector<NodeTrack> tracks(J);
  for (int j = 0; j < J; ++j) tracks[j].node = a.nodes[j]->mName.C_Str();
  // the world transform above each joint whose parent node is no joint (static)
  std::vector<Eigen::Matrix4d> above_static(J, Eigen::Matrix4d::Identity());
  for (int j = 0; j < J; ++j) {
    const aiNode* parent = a.nodes[j]->mParent;
    if (parent != nullptr && !joint_of.count(parent)) above_static[j] = DefaultGlobal(parent);
  }
  std::vector<Eigen::Matrix4d> g(J);
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int j = 0; j < J; ++j) {
      // the node's world transform: its bind transform turned with the joint, at its position
      g[j] = Eigen::Matrix4d::Identity();
      g[j].topLeftCorner<3, 3>() = w.rotation(t, j).toRotationMatrix() * a.bind[j].topLeftCorner<3, 3>();
      g[j].block<3, 1>(0, 3) = w.position(t, j);
      const auto pj = joint_of.find(a.nodes[j]->mParent);
      const Eigen::Matrix4d& above = pj != joint_of.end() ? g[pj->second] : above_static[j];
      const Eigen::Matrix4d local = above.inverse() * g[j];
      const Eigen::Matrix3d m = local.topLeftCorner<3, 3>();
      const Eigen::Vector3d scale(m.col(0).norm(), m.col(1).norm(), m.col(2).norm());
      tracks[j].translations.push_back(local.block<3, 1>(0, 3));
      tracks[j].scales.push_back(scale);
      Eigen::Matrix4d unscaled = Eigen::Matrix4d::Identity();
      unscaled.topLeftCorner<3, 3>() = m * scale.cwiseInverse().asDiagonal();
      tracks[j].rotations.push_back(Eigen::Quaterniond(RotationOf(unscaled)).normalized());
    }
  }
  return tracks;
}

}  // namespace anyrig
