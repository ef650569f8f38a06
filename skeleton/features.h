// Motion features (DESIGN.md section 3): the 26-D dynamic input per joint and frame, the
// 14-D output per joint, their exact inverse back to a Motion, contact labels, and the static
// per-joint and per-edge features of a rig.
//
// Input is normally a skeleton + motion in canonical form (Y up, reference pose facing +Z,
// height 1, ground at y = 0, motion root = joint 0); the math holds for any rig, and
// FeatureOptions::height scales the contact thresholds for rigs that are not height 1.
//
// Frames of reference:
//   heading theta_t   yaw about +Y of the root's forward axis (root-local +Z), see FrameHeading.
//   H_t               rotation about +Y by theta_t.
//   facing frame t    origin = root position projected on the ground (y = 0), axes rotated by H_t,
//                     so a vector v in the world is H_t^-1 v in the facing frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

// ---- Dynamic features F_m: [T, J, 26], row-major, index (t * J + j) * 26 + channel. ----
// q   [0, 6)   local rotation, first two matrix columns (QuaternionTo6D); root: H_t^-1 R_root.
// x   [6, 9)   joint world position in the facing frame of frame t.
// vq  [9, 15)  6D of R_{t-1}^-1 R_t (local rotations, root's full rotation); frame 0: identity.
// vx  [15, 18) H_t^-1 (p_t - p_{t-1}) * fps; frame 0: H_0^-1 (p_1 - p_0) * fps (0 if T == 1).
// r   [18, 22) root only, zero elsewhere: [theta_t - theta_{t-1} wrapped to [-pi, pi],
//              x and z of H_{t-1}^-1 (g_t - g_{t-1}) with g = root on the ground, root y];
//              frame 0: [0, 0, 0, root y] (the start pose is passed to the inverse instead).
// c   [22, 23) contact: 1 when y < contact_height * height and |p_t - p_{t-1}| * fps <
//              contact_speed * height (frame 0 uses the frame-0 vx speed), else 0.
// t   [23, 26) local translation minus the rest OFFSET for non-root joints (zero where the
//              translation is not animated); zero for the root (its translation is r).
constexpr int kFeatureQ = 0;
constexpr int kFeatureX = 6;
constexpr int kFeatureVq = 9;
constexpr int kFeatureVx = 15;
constexpr int kFeatureR = 18;
constexpr int kFeatureC = 22;
constexpr int kFeatureT = 23;
constexpr int kDynamicFeatureDim = 26;

// ---- Output features: [T, J, 14], the decoder's target: q 6, t 3, r 4, c 1. ----
constexpr int kOutputQ = 0;
constexpr int kOutputT = 6;
constexpr int kOutputR = 9;
constexpr int kOutputC = 13;
constexpr int kOutputFeatureDim = 14;

// Name of dynamic channel `c` in [0, 26): "q0".."q5", "x0".., "vq0".., "vx0".., "r0".., "c", "t0"..
const char* DynamicChannelName(int channel);

struct FeatureOptions {
  // Rig height in the motion's length unit; 1 for canonical rigs. Thresholds scale with it.
  double height = 1.0;
  // Contact needs the joint's height above the ground (y = 0) under this fraction of `height`
  // (0.1: 17 cm on a 1.7 m human; a planted ankle sits at about 0.085, toes at 0.03, knees 0.27).
  double contact_height = 0.1;
  // ... and its speed under this many heights per second (0.5: about 0.85 m/s on a human,
  // about the per-frame threshold HumanML3D uses). Infinity labels by height alone: in-place
  // keyframed loops (Quaternius) slide their stance feet backward at up to 2 heights/s.
  double contact_speed = 0.5;
};

// A block of per-joint, per-frame features, [T, J, D] row-major double in one vector.
struct FrameJointArray {
  int num_frames = 0;
  int num_joints = 0;
  int dim = 0;
  double fps = 30.0;
  std::vector<double> values;  // [T, J, dim]

  double* at(int t, int j) {
    return values.data() + (static_cast<size_t>(t) * num_joints + j) * dim;
  }
  const double* at(int t, int j) const {
    return values.data() + (static_cast<size_t>(t) * num_joints + j) * dim;
  }
  // Sets the shape and zero-fills (keeps capacity, so reuse does not allocate).
  void Reset(int frames, int joints, int dimension, double frames_per_second);
};
using DynamicFeatures = FrameJointArray;  // dim == kDynamicFeatureDim
using OutputFeatures = FrameJointArray;   // dim == kOutputFeatureDim

// Where the integration of r starts: the heading and ground position of the root at frame 0.
struct RootStart {
  double heading = 0.0;                                 // radians, theta_0
  Eigen::Vector2d ground_xz = Eigen::Vector2d::Zero();  // root x and z at frame 0
};

// Heading (radians, atan2(x, z)) of a root whose world rotation is `root_rotation`: the yaw of
// its forward axis (local +Z) projected on the ground. Within 30 degrees of vertical
// (horizontal length of the forward axis under 0.5) the root's up axis (local +Y), signed by
// -sign(forward.y), is blended in with weight 1 - length / 0.5; that sign makes it agree with
// the forward axis' own limit under a pure pitch, so the heading stays continuous (and equal
// to the forward axis' yaw for a pure pitch) through a root that points straight up or down,
// as when lying on the back or crawling. If both vanish the heading is 0. Never NaN.
double FrameHeading(const Eigen::Quaterniond& root_rotation);

// RootStart of `frame` (heading and ground position of joint 0 there); the default (heading
// 0 at the origin) when the motion has no such frame.
RootStart MotionRootStart(const Motion& motion, int frame = 0);

// Extracts F_m. Reuse one extractor (and one output array) across clips: after the first
// call of a given size nothing is allocated. Not thread-safe; use one per thread.
class FeatureExtractor {
 public:
  explicit FeatureExtractor(const FeatureOptions& options = {}) : options_(options) {}
  // Errors when the motion does not match the skeleton (joint count, array sizes, fps <= 0).
  Status Extract(const Skeleton& skeleton, const Motion& motion, DynamicFeatures* out);
  const FeatureOptions& options() const { return options_; }

 private:
  FeatureOptions options_;
  std::vector<Eigen::Quaterniond> world_rotation_;  // [J]
  std::vector<Eigen::Vector3d> world_position_;     // [2, J]: previous and current frame
  std::vector<Eigen::Quaterniond> local_rotation_;  // [2, J]: normalised, previous and current
};

// One-shot convenience around FeatureExtractor.
Result<DynamicFeatures> ComputeDynamicFeatures(const Skeleton& skeleton, const Motion& motion,
                                               const FeatureOptions& options = {});

// Selects the 14 output channels (q, t, r, c) from F_m: [T, J, 26] -> [T, J, 14].
OutputFeatures DynamicToOutput(const DynamicFeatures& dynamic);

// Inverse: (q, t, r) + rig -> Motion. Root: heading integrated from start.heading by r0,
// ground position from start.ground_xz by (r1, r2) rotated by the previous heading, height r3,
// rotation H_t * q; r0..r2 of frame 0 are not used (frame 0 sits at `start`), so a window cut
// from frame k of a clip decodes exactly with start = MotionRootStart(motion, k). Other joints:
// rotation from q (Gram-Schmidt, so network outputs work), translation OFFSET + t (t of the
// root is not used). Contact is ignored. Errors on a shape that does not match the rig.
Result<Motion> OutputToMotion(const Skeleton& skeleton, const OutputFeatures& output,
                              const RootStart& start = {});

// Joints (root excluded) whose local translation leaves the rest OFFSET by more than
// `tolerance` (motion length units; 0.01 = 1% of a canonical rig's height) in some frame:
// the ones whose `t` carries motion, the mask the statistics count t over. [J]
std::vector<bool> AnimatedTranslationJoints(const Skeleton& skeleton, const Motion& motion,
                                            double tolerance);

// For a target rig that has no translation channel on some joints: for each such joint j
// whose translation differs from its OFFSET, rotates the parent so that the bone parent->j
// points along the animated translation (direction kept, length stays the OFFSET's), and
// counter-rotates j and its siblings so their world rotations are unchanged. Where a parent
// has several such children, the one moved furthest from its OFFSET decides. Translations
// of those joints are reset to the OFFSET. `has_translation_channel` is [J]; the root is
// never folded. Errors on sizes that do not match.
Status FoldTranslationsIntoParents(const Skeleton& skeleton,
                                   const std::vector<bool>& has_translation_channel,
                                   Motion* motion);

// ---- Static features of a rig. ----
// Edge features: [depth, inverse depth] with depth = topological depth of the edge's child end
// (root depth 0, so depth >= 1) and inverse depth = 1 / (1 + depth); both directions of a bone
// carry the same two values.
constexpr int kEdgeFeatureDim = 2;

struct StaticFeatures {
  int num_joints = 0;
  std::vector<double> global_position;  // X_g [J, 3]: rest-pose world position, root at origin
  std::vector<double> local_offset;     // X_l [J, 3]: OFFSET from the parent (root: 0)
  std::vector<int> depth;               // [J] topological depth, root 0
  // Directed edges, 2 per bone: edge 2k = parent -> child, 2k+1 = child -> parent, for the
  // k-th non-root joint in index order.
  std::vector<int> edge_source;       // [E]
  std::vector<int> edge_target;       // [E]
  std::vector<double> edge_features;  // [E, 2]

  int num_edges() const { return static_cast<int>(edge_source.size()); }
};

StaticFeatures ComputeStaticFeatures(const Skeleton& skeleton);

}  // namespace anyrig
