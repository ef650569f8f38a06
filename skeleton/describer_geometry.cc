// The joint describer's geometry and structure (skeleton/describer_internal.h): limbs are
// one-sided subtrees (by names, or mirrored across the center line); they are classified as
// arms, legs, numbered leg pairs, wings, fins or appendages, with ground targets matched to
// their limbs; trunk joints become root, spine, neck, head, jaw, tail...; and every chain gets
// its levels (base, proximal, middle, distal, tip), digits and helpers.
#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "skeleton/describer_internal.h"

namespace anyrig::describer_internal {
namespace {

struct Limb {
  int top = -1;             // first joint of the limb; its parent is on the trunk
  int side = 0;             // +1 left, -1 right
  std::vector<int> joints;  // the top's subtree, index order
  bool named_side = false;  // some joint name states the side
  BodyPart part = BodyPart::kAppendage;
  int pair = 0;
  bool reaches_ground = false;
  bool ground_target = false;  // a single joint the animation puts on the ground
  int target_of = -1;          // index into limbs: the limb this target serves
  double lowest_y = 0.0;
};

class Analysis {
 public:
  Analysis(const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& positions,
           const std::vector<Eigen::Vector3d>& end_sites, const DescriberOptions& options)
      : sk_(skeleton), pos_(positions), ends_(end_sites), opt_(options) {}

  RigStructure Run();

 private:
  void Measure();
  void FindLimbs(int joint);
  bool OneSided(int joint, int* side) const;
  bool HasMirror(const Limb& limb) const;
  void ClassifyLimbs();
  void LabelAxial();
  std::vector<int> MainChain(const Limb& limb) const;
  bool GirdleShaped(const std::vector<int>& chain) const;
  void AssignLimbLevels(const Limb& limb, const std::vector<int>& chain, bool girdle);
  void AssignChainLevels(BodyPart part);
  void AssignRunLevels(BodyPart part, bool within_limbs);

  double X(int j) const { return pos_[j].x() - pos_[0].x(); }

  const Skeleton& sk_;
  const std::vector<Eigen::Vector3d>& pos_;
  const std::vector<Eigen::Vector3d>& ends_;
  const DescriberOptions& opt_;

  int num_ = 0;
  std::vector<std::vector<int>> children_;
  std::vector<std::vector<int>> subtree_;  // [J] joints of each subtree, index order
  std::vector<double> subtree_low_;        // [J] lowest y of the subtree, End Sites included
  std::vector<NameInfo> names_;
  std::vector<int> geo_side_;  // [J] +1, -1, 0 from the sign of x
  double height_ = 1.0, size_ = 1.0, ground_ = 0.0;
  std::vector<Limb> limbs_;
  std::vector<int> limb_of_;  // [J] index into limbs_ or -1 (trunk)
  std::vector<JointDescription> out_;
  int head_ = -1;
  std::vector<bool> carries_front_, carries_hind_;  // [J] front / hind limbs attach here
  bool limbless_ = false;  // no legs and no arms: the trunk itself moves the body
};

void Analysis::Measure() {
  num_ = sk_.num_joints();
  children_.assign(num_, {});
  for (int j = 1; j < num_; ++j) children_[sk_.parents[j]].push_back(j);
  Eigen::Vector3d lo = pos_[0], hi = pos_[0];
  for (const auto& p : pos_) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (const auto& p : ends_) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d extent = hi - lo;
  size_ = extent.maxCoeff();
  if (!(size_ > 1e-9)) size_ = 1.0;  // one joint, or every joint at one point
  height_ = extent.y() > 1e-3 * size_ ? extent.y() : size_;
  ground_ = lo.y();

  subtree_low_.assign(num_, 0.0);
  for (int j = 0; j < num_; ++j) subtree_low_[j] = pos_[j].y();
  for (size_t e = 0; e < sk_.end_sites.size() && e < ends_.size(); ++e) {
    const int p = sk_.end_sites[e].parent;
    if (p >= 0 && p < num_) subtree_low_[p] = std::min(subtree_low_[p], ends_[e].y());
  }
  for (int j = num_ - 1; j > 0; --j) {
    const int p = sk_.parents[j];
    subtree_low_[p] = std::min(subtree_low_[p], subtree_low_[j]);
  }
  subtree_.assign(num_, {});
  for (int j = num_ - 1; j >= 0; --j) {
    std::vector<int>& s = subtree_[j];
    s.push_back(j);
    for (int c : children_[j]) s.insert(s.end(), subtree_[c].begin(), subtree_[c].end());
    std::sort(s.begin(), s.end());
  }
  names_.resize(num_);
  geo_side_.assign(num_, 0);
  for (int j = 0; j < num_; ++j) {
    names_[j] = AnalyzeName(sk_.names[j]);
    const double x = X(j);
    if (std::abs(x) > opt_.side_tolerance * size_) geo_side_[j] = x > 0 ? 1 : -1;
  }
}

// A subtree is one-sided when its side votes nearly all agree: two per joint whose name states
// a side, one per joint off the center line. A few dissenting names (a mislabelled thumb) do
// not break a limb, and names outvote a rest pose that is wrong about the side.
bool Analysis::OneSided(int joint, int* side) const {
  int left = 0, right = 0;
  for (int j : subtree_[joint]) {
    if (names_[j].side > 0) left += 2;
    if (names_[j].side < 0) right += 2;
    if (geo_side_[j] > 0) ++left;
    if (geo_side_[j] < 0) ++right;
  }
  const int major = std::max(left, right), minor = std::min(left, right);
  if (major == 0 || 3 * minor > major) return false;
  *side = left > right ? 1 : -1;
  return true;
}

// An unnamed limb candidate counts only if another candidate mirrors it across x = x_root.
bool Analysis::HasMirror(const Limb& limb) const {
  const auto& a = limb.joints;
  for (int c = 1; c < num_; ++c) {
    if (std::binary_search(a.begin(), a.end(), c)) continue;
    int side = 0;
    if (subtree_[c].size() != a.size() || !OneSided(c, &side) || side != -limb.side) continue;
    double sum = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      Eigen::Vector3d m = pos_[subtree_[c][i]];
      m.x() = 2.0 * pos_[0].x() - m.x();
      sum += (m - pos_[a[i]]).norm();
    }
    if (sum / a.size() < opt_.mirror_tolerance * size_) return true;
  }
  return false;
}

void Analysis::FindLimbs(int joint) {
  for (int c : children_[joint]) {
    int side = 0;
    if (OneSided(c, &side)) {
      Limb limb;
      limb.top = c;
      limb.side = side;
      limb.joints = subtree_[c];
      for (int j : limb.joints) limb.named_side |= names_[j].side != 0;
      // Trunk parts that sway to one side (a tail, a head turned away) have no side name.
      bool axial_name = true;
      for (int j : limb.joints) {
        const auto& p = names_[j].part;
        axial_name &=
            p && (*p == BodyPart::kTail || *p == BodyPart::kSpine || *p == BodyPart::kNeck ||
                  *p == BodyPart::kHead || *p == BodyPart::kJaw || *p == BodyPart::kTongue);
      }
      if (limb.named_side || (!axial_name && HasMirror(limb))) {
        for (int j : limb.joints) limb_of_[j] = static_cast<int>(limbs_.size());
        limbs_.push_back(std::move(limb));
        continue;
      }
    }
    FindLimbs(c);
  }
}

void Analysis::ClassifyLimbs() {
  // Ground targets: single leaf joints at ground level hanging off the trunk (IK foot bones
  // the animation plants on the floor), matched to the nearest limb of the same side.
  const double ground_band = ground_ + opt_.ground_tolerance * height_;
  for (Limb& limb : limbs_) {
    limb.lowest_y = subtree_low_[limb.top];
    limb.reaches_ground = limb.lowest_y <= ground_band;
    const int j = limb.top;
    // A foot-named bone hanging off the root is a target wherever the rest pose puts it.
    limb.ground_target = limb.joints.size() == 1 && children_[j].empty() && sk_.parents[j] == 0 &&
                         names_[j].limb != LimbWord::kArm &&
                         (names_[j].ground_word || (!names_[j].part && pos_[j].y() <= ground_band));
  }
  for (size_t t = 0; t < limbs_.size(); ++t) {
    Limb& target = limbs_[t];
    if (!target.ground_target) continue;
    double best = 1e300;
    for (size_t i = 0; i < limbs_.size(); ++i) {
      const Limb& limb = limbs_[i];
      if (limb.ground_target || limb.side != target.side) continue;
      for (int j : limb.joints) {
        const double d = (pos_[j] - pos_[target.top]).norm();
        if (d < best) {
          best = d;
          target.target_of = static_cast<int>(i);
        }
      }
    }
    if (target.target_of >= 0) limbs_[target.target_of].reaches_ground = true;
  }

  // Name votes per limb.
  struct Votes {
    int arm = 0, leg = 0, front = 0, hind = 0;
    std::map<BodyPart, int> parts;
  };
  std::vector<Votes> votes(limbs_.size());
  for (size_t i = 0; i < limbs_.size(); ++i) {
    for (int j : limbs_[i].joints) {
      const NameInfo& n = names_[j];
      if (n.limb == LimbWord::kArm) ++votes[i].arm;
      if (n.limb == LimbWord::kLeg) ++votes[i].leg;
      if (n.front_back > 0) ++votes[i].front;
      if (n.front_back < 0) ++votes[i].hind;
      if (n.part && *n.part != BodyPart::kSpine && *n.part != BodyPart::kHead &&
          *n.part != BodyPart::kNeck) {
        ++votes[i].parts[*n.part];
      }
    }
  }
  const Eigen::Vector3d extent_hint(0, 0, 0);
  (void)extent_hint;
  std::vector<int> legs, arms, open;
  for (size_t i = 0; i < limbs_.size(); ++i) {
    Limb& limb = limbs_[i];
    if (limb.ground_target) continue;
    const Votes& v = votes[i];
    int special_votes = 0;
    BodyPart special = BodyPart::kAppendage;
    for (const auto& [part, count] : v.parts) {
      if (count > special_votes) {
        special_votes = count;
        special = part;
      }
    }
    if (special_votes > 0 && special_votes >= std::max(v.arm, v.leg)) {
      limb.part = special;
    } else if (v.leg > v.arm) {
      legs.push_back(static_cast<int>(i));
    } else if (v.arm > 0) {
      arms.push_back(static_cast<int>(i));
    } else {
      open.push_back(static_cast<int>(i));
    }
  }
  // Unnamed limbs: a chain that reaches the ground is a leg (a single joint there is more
  // likely a fin or a claw of a body lying on the ground).
  for (auto it = open.begin(); it != open.end();) {
    if (limbs_[*it].reaches_ground && limbs_[*it].joints.size() >= 2) {
      legs.push_back(*it);
      it = open.erase(it);
    } else {
      ++it;
    }
  }
  std::sort(legs.begin(), legs.end());

  // Pairs of legs, front to back by where each leg leaves the trunk.
  auto attach_z = [&](int i) { return pos_[limbs_[i].top].z(); };
  std::vector<int> left, right;
  for (int i : legs) (limbs_[i].side > 0 ? left : right).push_back(i);
  auto front_first = [&](int a, int b) {
    if (attach_z(a) != attach_z(b)) return attach_z(a) > attach_z(b);
    return a < b;
  };
  std::sort(left.begin(), left.end(), front_first);
  std::sort(right.begin(), right.end(), front_first);
  const int pairs = static_cast<int>(std::max(left.size(), right.size()));
  auto rank_of = [&](int i) {
    const auto& side = limbs_[i].side > 0 ? left : right;
    const int rank = static_cast<int>(std::find(side.begin(), side.end(), i) - side.begin());
    // With unequal counts, scale the rank onto the longer side's pairs.
    if (side.size() < static_cast<size_t>(pairs) && side.size() > 1) {
      return static_cast<int>(std::lround(rank * (pairs - 1.0) / (side.size() - 1.0)));
    }
    return rank;
  };
  bool names_tell_front_back = pairs == 2;
  for (int i : legs) names_tell_front_back &= votes[i].front != votes[i].hind;
  for (int i : legs) {
    Limb& limb = limbs_[i];
    if (pairs >= 3) {
      limb.part = BodyPart::kLegPair;
      limb.pair = rank_of(i) + 1;
    } else if (pairs == 2) {
      const bool front = names_tell_front_back ? votes[i].front > votes[i].hind : rank_of(i) == 0;
      limb.part = front ? BodyPart::kFrontLeg : BodyPart::kHindLeg;
    } else {
      limb.part = votes[i].front > votes[i].hind ? BodyPart::kFrontLeg : BodyPart::kHindLeg;
    }
  }
  // Front legs that stay off the ground while the hind legs carry the body are arms.
  if (pairs == 2) {
    bool front_down = false, hind_down = false;
    for (int i : legs) {
      (limbs_[i].part == BodyPart::kFrontLeg ? front_down : hind_down) |= limbs_[i].reaches_ground;
    }
    if (!front_down && hind_down) {
      for (int i : legs) {
        if (limbs_[i].part == BodyPart::kFrontLeg) limbs_[i].part = BodyPart::kArm;
      }
    }
  }
  for (int i : arms) limbs_[i].part = BodyPart::kArm;
  // Unnamed limbs off the ground: arms of a body that stands on one pair of legs, fins of a
  // long body without legs, otherwise plain appendages.
  const double z_extent = [&] {
    double lo = pos_[0].z(), hi = pos_[0].z();
    for (const auto& p : pos_) {
      lo = std::min(lo, p.z());
      hi = std::max(hi, p.z());
    }
    return hi - lo;
  }();
  for (int i : open) {
    Limb& limb = limbs_[i];
    if (pairs == 1) {
      limb.part = BodyPart::kArm;
    } else if (pairs == 0 && arms.empty() && z_extent > 1.5 * height_) {
      limb.part = BodyPart::kFin;
    } else {
      limb.part = BodyPart::kAppendage;
    }
  }
  for (Limb& target : limbs_) {
    if (!target.ground_target) continue;
    if (target.target_of >= 0) {
      target.part = limbs_[target.target_of].part;
      target.pair = limbs_[target.target_of].pair;
    } else {
      target.part = BodyPart::kAppendage;
    }
  }
  bool has_walking_or_arms = !arms.empty() || !legs.empty();
  for (int i : open) has_walking_or_arms |= limbs_[i].part == BodyPart::kArm;
  limbless_ = !has_walking_or_arms;
}

void Analysis::LabelAxial() {
  std::vector<int> axial;
  for (int j = 0; j < num_; ++j) {
    if (limb_of_[j] < 0) axial.push_back(j);
  }
  // The head: the shallowest trunk joint named "head" (then "face"/"skull"), else the trunk
  // end farthest forward and up.
  for (bool literal : {true, false}) {
    for (int j : axial) {
      if (head_ < 0 && names_[j].part == BodyPart::kHead && (!literal || names_[j].head_word)) {
        head_ = j;
      }
    }
  }
  if (head_ < 0) {
    double best = -1e300;
    for (int j : axial) {
      if (j == 0) continue;
      bool leaf = true;
      for (int c : children_[j]) leaf &= limb_of_[c] >= 0;
      if (!leaf || names_[j].part) continue;
      const double score = (pos_[j].z() - pos_[0].z()) + (pos_[j].y() - pos_[0].y());
      if (score > best) {
        best = score;
        head_ = j;
      }
    }
  }
  std::vector<bool> on_path(num_, false);
  for (int j = head_; j > 0; j = sk_.parents[j]) on_path[j] = true;
  // The last path joint that carries front limbs, arms or wings: the neck starts after it.
  int shoulder = -1;
  for (const Limb& limb : limbs_) {
    const int a = sk_.parents[limb.top];
    const bool carrier = limb.part == BodyPart::kArm || limb.part == BodyPart::kFrontLeg ||
                         limb.part == BodyPart::kLegPair || limb.part == BodyPart::kWing;
    if (carrier && a >= 0 && on_path[a] && a != head_ && (shoulder < 0 || a > shoulder)) {
      shoulder = a;
    }
  }
  const Eigen::Vector3d head_pos = head_ >= 0 ? pos_[head_] : pos_[0];
  for (int j : axial) {
    JointDescription& d = out_[j];
    d.side = names_[j].side > 0 ? JointSide::kLeft
                                : (names_[j].side < 0 ? JointSide::kRight : JointSide::kCenter);
    if (j == 0) {
      d.part = BodyPart::kRoot;
      continue;
    }
    if (j == head_) {
      d.part = BodyPart::kHead;
      continue;
    }
    const int parent = sk_.parents[j];
    const BodyPart parent_part = out_[parent].part;
    if (names_[j].part) {
      d.part = *names_[j].part;
      // An abdomen that hangs off the head path and runs backward is a rear body segment
      // (insects, spiders), which moves like a tail; on the path it is a spine segment.
      const auto& tk = names_[j].tokens;
      if (d.part == BodyPart::kSpine && !on_path[j] &&
          std::find(tk.begin(), tk.end(), "abdomen") != tk.end() &&
          pos_[j].z() < pos_[parent].z()) {
        d.part = BodyPart::kTail;
      }
      continue;
    }
    if (limb_of_[parent] < 0 &&
        (parent_part == BodyPart::kTail || parent_part == BodyPart::kJaw ||
         parent_part == BodyPart::kTongue || parent_part == BodyPart::kEar ||
         parent_part == BodyPart::kFin || parent_part == BodyPart::kWing ||
         parent_part == BodyPart::kSoftTissue)) {
      d.part = parent_part;
      continue;
    }
    if (on_path[j]) {
      d.part = (shoulder >= 0 && j > shoulder) ? BodyPart::kNeck : BodyPart::kSpine;
      continue;
    }
    // Off the head path: below the head is a jaw, above it part of the head; a branch that
    // runs backward is a tail; anything else is a trunk branch.
    int under_head = j;
    while (under_head > 0 && under_head != head_) under_head = sk_.parents[under_head];
    if (head_ > 0 && under_head == head_) {
      d.part = pos_[j].y() < head_pos.y() ? BodyPart::kJaw : BodyPart::kHead;
      continue;
    }
    int a = parent;
    while (a > 0 && !on_path[a]) a = sk_.parents[a];
    double end_z = pos_[j].z();
    for (int s : subtree_[j]) end_z = std::min(end_z, pos_[s].z());
    d.part = end_z < pos_[a].z() - 0.05 * size_ ? BodyPart::kTail : BodyPart::kSpine;
  }
}

// Level of joint `i` in a chain of `n` joints of a trunk part or a simple appendage.
ChainLevel RunLevel(int i, int n) {
  if (n <= 1 || i == 0) return ChainLevel::kBase;
  if (i >= n - 1) return ChainLevel::kTip;
  if (n == 3) return ChainLevel::kMiddle;
  if (i == 1) return ChainLevel::kProximal;
  if (i == n - 2) return ChainLevel::kDistal;
  return ChainLevel::kMiddle;
}

// Chains of one part (tail, ear, tongue...): position counted in same-part ancestors, length
// = that count plus the deepest same-part descendant run.
void Analysis::AssignRunLevels(BodyPart part, bool within_limbs) {
  std::vector<int> index(num_, -1), below(num_, 0);
  for (int j = 0; j < num_; ++j) {
    if (out_[j].part != part || (limb_of_[j] >= 0) != within_limbs) continue;
    const int p = sk_.parents[j];
    index[j] = (p >= 0 && index[p] >= 0 && limb_of_[p] == limb_of_[j]) ? index[p] + 1 : 0;
  }
  for (int j = num_ - 1; j > 0; --j) {
    const int p = sk_.parents[j];
    if (index[j] >= 0 && index[p] >= 0 && limb_of_[p] == limb_of_[j]) {
      below[p] = std::max(below[p], below[j] + 1);
    }
  }
  // Every joint of a run gets the run's full length: walk down from each run start.
  std::vector<int> length(num_, 0);
  for (int j = 0; j < num_; ++j) {
    if (index[j] < 0) continue;
    const int p = sk_.parents[j];
    length[j] = index[j] == 0 ? below[j] + 1 : std::max(length[p], index[j] + below[j] + 1);
  }
  for (int j = 0; j < num_; ++j) {
    if (index[j] >= 0) out_[j].level = RunLevel(index[j], length[j]);
  }
}

// Trunk parts (spine, neck): the level is the fraction of same-part ancestors.
void Analysis::AssignChainLevels(BodyPart part) {
  std::vector<int> depth(num_, -1);
  int deepest = 0;
  for (int j = 0; j < num_; ++j) {
    if (out_[j].part != part || limb_of_[j] >= 0) continue;
    int k = 0;
    for (int a = sk_.parents[j]; a >= 0; a = sk_.parents[a]) k += out_[a].part == part;
    depth[j] = k;
    deepest = std::max(deepest, k);
  }
  for (int j = 0; j < num_; ++j) {
    if (depth[j] < 0) continue;
    ChainLevel level = ChainLevel::kBase;
    if (depth[j] > 0) {
      const double f = static_cast<double>(depth[j]) / deepest;
      level = f <= 1.0 / 3 ? ChainLevel::kProximal
                           : (f <= 2.0 / 3 ? ChainLevel::kMiddle : ChainLevel::kDistal);
    }
    out_[j].level = level;
  }
}

// Main chain of a limb: from the top, follow the child that is no helper or digit and leads to
// the longest chain; stop at a joint that fans out into three or more (a hand with fingers).
std::vector<int> Analysis::MainChain(const Limb& limb) const {
  std::vector<int> height(num_, 0);
  for (int j = num_ - 1; j > 0; --j) {
    height[sk_.parents[j]] = std::max(height[sk_.parents[j]], height[j] + 1);
  }
  std::vector<int> chain = {limb.top};
  for (;;) {
    const int j = chain.back();
    std::vector<int> next;
    for (int c : children_[j]) {
      if (!names_[c].helper) next.push_back(c);
    }
    if (next.empty() || next.size() >= 3) break;
    int best = next[0];
    for (int c : next) {
      const bool c_digit = names_[c].digit, b_digit = names_[best].digit;
      if ((c_digit != b_digit && !c_digit) || (c_digit == b_digit && height[c] > height[best])) {
        best = c;
      }
    }
    chain.push_back(best);
  }
  return chain;
}

// The first segment of the chain looks like a girdle bone (clavicle, hip joint): short before
// a long segment, or running sideways before a segment that does not.
bool Analysis::GirdleShaped(const std::vector<int>& chain) const {
  if (chain.size() < 3) return false;
  const Eigen::Vector3d first = pos_[chain[1]] - pos_[chain[0]];
  const Eigen::Vector3d second = pos_[chain[2]] - pos_[chain[1]];
  auto sideways = [](const Eigen::Vector3d& v) { return std::abs(v.x()) >= 0.7 * v.norm(); };
  return first.norm() < 0.6 * second.norm() || (sideways(first) && !sideways(second));
}

void Analysis::AssignLimbLevels(const Limb& limb, const std::vector<int>& chain, bool girdle) {
  const int n = static_cast<int>(chain.size());
  int distal = -1;
  for (int i = 0; i < n && distal < 0; ++i) {
    if (names_[chain[i]].level == ChainLevel::kDistal) distal = i;
  }
  // A digit on the main chain ends it: the joint before it is the distal one.
  for (int i = 1; i < n && distal < 0; ++i) {
    if (names_[chain[i]].digit) distal = i - 1;
  }
  bool distal_below = false;  // distal-named joints fan out after the chain (palms)
  if (distal < 0) {
    for (int c : children_[chain.back()]) {
      distal_below |= names_[c].level == ChainLevel::kDistal && !names_[c].digit;
    }
  }
  if (distal < 0 && !distal_below) {
    distal = n - 1;
    // A short last segment after a long one is a toe or a claw beyond the distal joint.
    if (n >= 4) {
      const double last = (pos_[chain[n - 1]] - pos_[chain[n - 2]]).norm();
      const double before = (pos_[chain[n - 2]] - pos_[chain[n - 3]]).norm();
      if (last < 0.5 * before) distal = n - 2;
    }
  }
  const int end = distal >= 0 ? distal : n;  // joints before `end` are base..middle
  std::vector<ChainLevel> levels(n, ChainLevel::kMiddle);
  for (int i = 0; i < n; ++i) {
    const auto& hint = names_[chain[i]].level;
    if (distal >= 0 && i > distal) {
      levels[i] = ChainLevel::kTip;
    } else if (i == distal) {
      levels[i] = ChainLevel::kDistal;
    } else if (i == 0) {
      // The base is a girdle bone: named so, or shaped so (decided per limb family).
      if (hint && *hint < ChainLevel::kDistal) {
        levels[i] = *hint;
      } else {
        levels[i] = girdle ? ChainLevel::kBase : ChainLevel::kProximal;
      }
    } else if (hint && *hint > ChainLevel::kBase && *hint < ChainLevel::kDistal) {
      levels[i] = *hint;
    } else {
      levels[i] =
          levels[i - 1] < ChainLevel::kProximal ? ChainLevel::kProximal : ChainLevel::kMiddle;
    }
    // Along the chain the level never goes back, and only one joint is proximal.
    if (i > 0 && i < end && levels[i] <= levels[i - 1] && levels[i - 1] >= ChainLevel::kProximal) {
      levels[i] = ChainLevel::kMiddle;
    }
    if (i > 0 && i < end && levels[i] < levels[i - 1]) levels[i] = levels[i - 1];
  }
  std::vector<bool> on_chain(num_, false);
  for (int i = 0; i < n; ++i) {
    on_chain[chain[i]] = true;
    out_[chain[i]].level = levels[i];
    out_[chain[i]].segment = names_[chain[i]].digit && levels[i] == ChainLevel::kTip
                                 ? LimbSegment::kDigit
                                 : LimbSegment::kMain;
  }
  // Off the main chain: helpers take their parent's level; named hand or foot parts keep
  // their word; everything past the distal joint is a digit.
  for (int j : limb.joints) {
    if (on_chain[j]) continue;
    const int p = sk_.parents[j];
    JointDescription& d = out_[j];
    if (names_[j].helper) {
      d.segment = LimbSegment::kHelper;
      d.level = out_[p].level;
    } else if (names_[j].level == ChainLevel::kDistal && !names_[j].digit &&
               out_[p].level < ChainLevel::kDistal) {
      d.segment = LimbSegment::kMain;
      d.level = ChainLevel::kDistal;
    } else {
      d.segment = LimbSegment::kDigit;
      d.level = ChainLevel::kTip;
    }
  }
  // Digits: which one (from the names, inherited along the digit's chain) and where along it.
  std::vector<int> index(num_, -1), below(num_, 0);
  for (int j : limb.joints) {
    JointDescription& d = out_[j];
    if (d.segment != LimbSegment::kDigit) continue;
    const int p = sk_.parents[j];
    const bool continues =
        p >= 0 && out_[p].segment == LimbSegment::kDigit && limb_of_[p] == limb_of_[j];
    d.digit = names_[j].digit_index ? names_[j].digit_index : (continues ? out_[p].digit : 0);
    index[j] = continues && out_[p].digit == d.digit ? index[p] + 1 : 0;
  }
  for (auto it = limb.joints.rbegin(); it != limb.joints.rend(); ++it) {
    const int j = *it, p = sk_.parents[j];
    if (index[j] > 0) below[p] = std::max(below[p], below[j] + 1);
  }
  std::vector<int> length(num_, 0);
  for (int j : limb.joints) {
    if (index[j] < 0) continue;
    length[j] = index[j] == 0 ? below[j] + 1 : length[sk_.parents[j]];
    out_[j].level = length[j] <= 1 ? ChainLevel::kTip : RunLevel(index[j], length[j]);
    // Digits read base, middle, tip.
    if (out_[j].level == ChainLevel::kProximal || out_[j].level == ChainLevel::kDistal) {
      out_[j].level = ChainLevel::kMiddle;
    }
  }
}

RigStructure Analysis::Run() {
  Measure();
  out_.assign(num_, JointDescription());
  limb_of_.assign(num_, -1);
  FindLimbs(0);
  ClassifyLimbs();
  for (const Limb& limb : limbs_) {
    for (int j : limb.joints) {
      JointDescription& d = out_[j];
      d.side = limb.side > 0 ? JointSide::kLeft : JointSide::kRight;
      d.name_conflicts_with_side = names_[j].side != 0 && names_[j].side != limb.side;
      d.part = limb.part;
      d.pair = limb.pair;
    }
  }
  LabelAxial();
  carries_front_.assign(num_, false);
  carries_hind_.assign(num_, false);
  for (const Limb& limb : limbs_) {
    const int a = sk_.parents[limb.top];
    if (limb.ground_target || a < 0) continue;
    const BodyPart p = limb.part;
    if (p == BodyPart::kArm || p == BodyPart::kFrontLeg || p == BodyPart::kWing ||
        (p == BodyPart::kLegPair && limb.pair == 1)) {
      carries_front_[a] = true;
    }
    if (p == BodyPart::kHindLeg || p == BodyPart::kLegPair) carries_hind_[a] = true;
  }
  // Whether limbs start with a girdle bone is voted per family (both arms, both hind legs,
  // one pair of legs), so a pose that differs left and right cannot make them read apart.
  std::vector<std::vector<int>> chains(limbs_.size());
  std::map<std::pair<BodyPart, int>, std::pair<int, int>> girdle_votes;  // yes, all
  auto is_walking_limb = [](BodyPart p) {
    return p == BodyPart::kArm || p == BodyPart::kFrontLeg || p == BodyPart::kHindLeg ||
           p == BodyPart::kLegPair;
  };
  for (size_t i = 0; i < limbs_.size(); ++i) {
    if (limbs_[i].ground_target || !is_walking_limb(limbs_[i].part)) continue;
    chains[i] = MainChain(limbs_[i]);
    auto& votes = girdle_votes[{limbs_[i].part, limbs_[i].pair}];
    votes.first += GirdleShaped(chains[i]);
    ++votes.second;
  }
  for (size_t i = 0; i < limbs_.size(); ++i) {
    const Limb& limb = limbs_[i];
    if (limb.ground_target) {
      out_[limb.top].segment = LimbSegment::kGroundTarget;
      out_[limb.top].level = ChainLevel::kTip;
    } else if (is_walking_limb(limb.part)) {
      const auto& votes = girdle_votes[{limb.part, limb.pair}];
      AssignLimbLevels(limb, chains[i], 2 * votes.first >= votes.second);
    }
  }
  for (BodyPart p :
       {BodyPart::kTail, BodyPart::kTongue, BodyPart::kJaw, BodyPart::kEar, BodyPart::kEye,
        BodyPart::kWing, BodyPart::kFin, BodyPart::kSoftTissue, BodyPart::kAppendage}) {
    AssignRunLevels(p, false);
    AssignRunLevels(p, true);
  }
  AssignChainLevels(BodyPart::kSpine);
  AssignChainLevels(BodyPart::kNeck);
  for (int j = 0; j < num_; ++j) {
    if (out_[j].part == BodyPart::kRoot) out_[j].level = ChainLevel::kBase;
    if (out_[j].part == BodyPart::kHead) out_[j].level = ChainLevel::kTip;
  }
  return {out_, carries_front_, carries_hind_, limbless_};
}

}  // namespace

RigStructure AnalyzeStructure(const Skeleton& skeleton,
                              const std::vector<Eigen::Vector3d>& joint_positions,
                              const std::vector<Eigen::Vector3d>& end_site_positions,
                              const DescriberOptions& options) {
  Analysis analysis(skeleton, joint_positions, end_site_positions, options);
  return analysis.Run();
}

}  // namespace anyrig::describer_internal
