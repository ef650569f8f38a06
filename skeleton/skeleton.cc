#include "skeleton/skeleton.h"

#include <unordered_set>

namespace anyrig {

const char* ChannelName(Channel c) {
  switch (c) {
    case Channel::kXposition: return "Xposition";
    case Channel::kYposition: return "Yposition";
    case Channel::kZposition: return "Zposition";
    case Channel::kXrotation: return "Xrotation";
    case Channel::kYrotation: return "Yrotation";
    case Channel::kZrotation: return "Zrotation";
  }
  return "?";
}

bool IsPositionChannel(Channel c) {
  return c == Channel::kXposition || c == Channel::kYposition || c == Channel::kZposition;
}

bool Skeleton::HasPositionChannels(int joint) const {
  for (Channel c : channels[joint]) {
    if (IsPositionChannel(c)) return true;
  }
  return false;
}

std::vector<int> Skeleton::Children(int joint) const {
  std::vector<int> out;
  for (int j = joint + 1; j < num_joints(); ++j) {
    if (parents[j] == joint) out.push_back(j);
  }
  return out;
}

int Skeleton::Find(const std::string& name) const {
  for (int j = 0; j < num_joints(); ++j) {
    if (names[j] == name) return j;
  }
  return -1;
}

Status Skeleton::Validate() const {
  const size_t n = names.size();
  if (n == 0) return Status::Error("skeleton has no joints");
  if (parents.size() != n || offsets.size() != n || channels.size() != n) {
    return Status::Error("skeleton arrays have different lengths");
  }
  if (parents[0] != -1) return Status::Error("joint 0 ('" + names[0] + "') must be the root");
  std::unordered_set<std::string> seen;
  for (size_t j = 0; j < n; ++j) {
    if (j > 0 && (parents[j] < 0 || parents[j] >= static_cast<int>(j))) {
      return Status::Error("joint '" + names[j] + "' must have a parent listed before it");
    }
    if (!seen.insert(names[j]).second) {
      return Status::Error("duplicate joint name '" + names[j] + "'");
    }
    if (!offsets[j].allFinite()) return Status::Error("joint '" + names[j] + "' has a non-finite offset");
  }
  for (const EndSite& e : end_sites) {
    if (e.parent < 0 || e.parent >= static_cast<int>(n)) return Status::Error("End Site with an invalid parent");
  }
  return Status::Ok();
}

Motion Motion::RestPose(const Skeleton& skeleton, int frames, double fps) {
  Motion m;
  m.fps = fps;
  m.num_frames = frames;
  m.num_joints = skeleton.num_joints();
  m.rotations.assign(static_cast<size_t>(frames) * m.num_joints, Eigen::Quaterniond::Identity());
  m.translations.resize(static_cast<size_t>(frames) * m.num_joints);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < m.num_joints; ++j) m.translation(t, j) = skeleton.offsets[j];
  }
  return m;
}

}  // namespace anyrig
