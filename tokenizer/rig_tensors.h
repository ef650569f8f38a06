// What the network needs to know about one rig, as tensors: the static inputs of the
// modulation (normalised [X_g; X_l] and the joint-description embeddings X_t), the directed
// skeleton edges with their depth features, and what FK needs (canonical offsets, parents by
// depth level, which joints carry an animated translation).
#pragma once

#include <torch/torch.h>

#include <vector>

namespace anyrig::tokenizer {

struct RigTensors {
  int num_joints = 0;
  torch::Tensor static_input;   // [J, 6] normalised [X_g; X_l]
  torch::Tensor text;           // [J, text_dim] X_t
  torch::Tensor edge_source;    // [E] int64, directed edges (both directions of every bone)
  torch::Tensor edge_target;    // [E] int64
  torch::Tensor edge_features;  // [E, 2] [depth, 1 / (1 + depth)]
  torch::Tensor offsets;        // [J, 3] canonical rest offsets (rig height 1)
  torch::Tensor animated;       // [J] 1 where the joint's translation channel t is carried
  torch::Tensor root_mask;      // [J] 1 at joint 0 (where r lives)
  std::vector<int> parents;     // [J]
  // FK by depth level: level_joints[l] are the joints of depth l, level_parent_slot[l][k] the
  // position of level_joints[l][k]'s parent inside level_joints[l - 1]; joint_order is the
  // permutation from joint index to its slot in the levels concatenated.
  std::vector<torch::Tensor> level_joints;       // [n_l] int64
  std::vector<torch::Tensor> level_parent_slot;  // [n_l] int64
  torch::Tensor joint_order;                     // [J] int64
};

// Builds the FK level tables, the masks and the edge tensors from `parents` (parents[j] < j),
// `offsets` [J*3], `animated` [J], `edge_*` as skeleton/features.h gives them.
RigTensors MakeRigTensors(const std::vector<int>& parents, const std::vector<double>& offsets,
                          const std::vector<bool>& animated,
                          const std::vector<int>& edge_source, const std::vector<int>& edge_target,
                          const std::vector<double>& edge_features,
                          const std::vector<double>& static_input,  // [J*6] normalised
                          const std::vector<float>& text, int text_dim);

}  // namespace anyrig::tokenizer
