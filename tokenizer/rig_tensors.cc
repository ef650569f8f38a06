#include "tokenizer/rig_tensors.h"

namespace anyrig::tokenizer {

namespace {
torch::Tensor Doubles(const std::vector<double>& v, std::vector<int64_t> shape) {
  return torch::tensor(v, torch::kDouble).to(torch::kFloat).reshape(shape);
}
torch::Tensor Longs(const std::vector<int>& v) {
  std::vector<int64_t> w(v.begin(), v.end());
  return torch::tensor(w, torch::kLong);
}
}  // namespace

RigTensors MakeRigTensors(const std::vector<int>& parents, const std::vector<double>& offsets,
                          const std::vector<bool>& animated,
                          const std::vector<int>& edge_source, const std::vector<int>& edge_target,
                          const std::vector<double>& edge_features,
                          const std::vector<double>& static_input,
                          const std::vector<float>& text, int text_dim) {
  const int J = static_cast<int>(parents.size());
  TORCH_CHECK(J >= 1, "a rig needs at least one joint");
  TORCH_CHECK(offsets.size() == static_cast<size_t>(J) * 3, "offsets: expected ", J * 3,
              " values, got ", offsets.size());
  TORCH_CHECK(animated.size() == static_cast<size_t>(J), "animated: expected ", J);
  TORCH_CHECK(static_input.size() == static_cast<size_t>(J) * 6, "static input: expected ", J * 6);
  TORCH_CHECK(text.size() == static_cast<size_t>(J) * text_dim, "text: expected ", J * text_dim,
              " values, got ", text.size());
  RigTensors rig;
  rig.num_joints = J;
  rig.parents = parents;
  rig.offsets = Doubles(offsets, {J, 3});
  std::vector<double> anim(J), root(J, 0.0);
  for (int j = 0; j < J; ++j) anim[j] = (j > 0 && animated[j]) ? 1.0 : 0.0;
  root[0] = 1.0;
  rig.animated = Doubles(anim, {J});
  rig.root_mask = Doubles(root, {J});
  rig.static_input = Doubles(static_input, {J, 6});
  rig.text = torch::from_blob(const_cast<float*>(text.data()), {J, text_dim}, torch::kFloat).clone();
  rig.edge_source = Longs(edge_source);
  rig.edge_target = Longs(edge_target);
  rig.edge_features =
      Doubles(edge_features, {static_cast<int64_t>(edge_source.size()), 2});

  std::vector<int> depth(J, 0);
  int max_depth = 0;
  for (int j = 1; j < J; ++j) {
    TORCH_CHECK(parents[j] >= 0 && parents[j] < j, "parents[", j, "] = ", parents[j],
                " must be in [0, ", j, ")");
    depth[j] = depth[parents[j]] + 1;
    max_depth = std::max(max_depth, depth[j]);
  }
  TORCH_CHECK(parents[0] == -1, "joint 0 must be the root");
  std::vector<std::vector<int>> levels(max_depth + 1);
  std::vector<int> slot(J, 0);
  for (int j = 0; j < J; ++j) {
    slot[j] = static_cast<int>(levels[depth[j]].size());
    levels[depth[j]].push_back(j);
  }
  std::vector<int> order(J);
  int base = 0;
  for (int l = 0; l <= max_depth; ++l) {
    std::vector<int> parent_slot;
    for (int j : levels[l]) {
      order[j] = base + slot[j];
      if (l > 0) parent_slot.push_back(slot[parents[j]]);
    }
    base += static_cast<int>(levels[l].size());
    rig.level_joints.push_back(Longs(levels[l]));
    rig.level_parent_slot.push_back(Longs(parent_slot));
  }
  rig.joint_order = Longs(order);
  return rig;
}

}  // namespace anyrig::tokenizer
