#include "tokenizer/fk.h"

#include "skeleton/features.h"

namespace anyrig::tokenizer {

namespace F = torch::nn::functional;

torch::Tensor SixDToMatrix(const torch::Tensor& six) {
  const torch::Tensor a = six.narrow(-1, 0, 3), b = six.narrow(-1, 3, 3);
  const torch::Tensor c0 = F::normalize(a, F::NormalizeFuncOptions().dim(-1).eps(1e-6));
  const torch::Tensor c1 = F::normalize(b - (c0 * b).sum(-1, true) * c0,
                                        F::NormalizeFuncOptions().dim(-1).eps(1e-6));
  const torch::Tensor c2 = torch::cross(c0, c1, -1);
  return torch::stack({c0, c1, c2}, -1);  // columns
}

torch::Tensor FacingPositions(const torch::Tensor& output, const RigTensors& rig) {
  TORCH_CHECK(output.dim() == 4 && output.size(2) == rig.num_joints &&
                  output.size(3) == kOutputFeatureDim,
              "FacingPositions: expected [B, T, ", rig.num_joints, ", 14], got ", output.sizes());
  const int64_t B = output.size(0), T = output.size(1);
  const torch::Tensor rotation = SixDToMatrix(output.narrow(-1, kOutputQ, 6));  // [B,T,J,3,3]
  // offset + t where t is carried (the network's t elsewhere is ignored, as in OutputToMotion)
  const torch::Tensor bone =
      rig.offsets + output.narrow(-1, kOutputT, 3) * rig.animated.unsqueeze(-1);  // [B,T,J,3]
  std::vector<torch::Tensor> world_rot, world_pos;
  {
    const torch::Tensor root = torch::zeros({B, T, 1, 3}, output.options());
    const torch::Tensor height = output.narrow(2, 0, 1).narrow(-1, kOutputR + 3, 1);
    world_pos.push_back(torch::cat({root.narrow(-1, 0, 1), height, root.narrow(-1, 0, 1)}, -1));
    world_rot.push_back(rotation.narrow(2, 0, 1));
  }
  for (size_t l = 1; l < rig.level_joints.size(); ++l) {
    const torch::Tensor& joints = rig.level_joints[l];
    const torch::Tensor& slots = rig.level_parent_slot[l];
    const torch::Tensor parent_rot = world_rot[l - 1].index_select(2, slots);  // [B,T,n,3,3]
    const torch::Tensor parent_pos = world_pos[l - 1].index_select(2, slots);  // [B,T,n,3]
    const torch::Tensor local = rotation.index_select(2, joints);
    const torch::Tensor offset = bone.index_select(2, joints).unsqueeze(-1);   // [B,T,n,3,1]
    world_rot.push_back(torch::matmul(parent_rot, local));
    world_pos.push_back(parent_pos + torch::matmul(parent_rot, offset).squeeze(-1));
  }
  return torch::cat(world_pos, 2).index_select(2, rig.joint_order);
}

torch::Tensor WorldPositions(const torch::Tensor& facing, const torch::Tensor& root_r) {
  const int64_t T = facing.size(1);
  // heading theta_t = sum of r0 over frames 1..t (frame 0's r0 is not used)
  torch::Tensor dtheta = root_r.select(-1, 0).clone();
  dtheta.select(1, 0).zero_();
  const torch::Tensor theta = dtheta.cumsum(1);  // [B,T]
  // ground step t: R(theta_{t-1}) [r1, r2]; frame 0 sits at the origin
  torch::Tensor prev = torch::cat({torch::zeros_like(theta.narrow(1, 0, 1)),
                                   theta.narrow(1, 0, T - 1)}, 1);
  const torch::Tensor dx = root_r.select(-1, 1), dz = root_r.select(-1, 2);
  const torch::Tensor cp = torch::cos(prev), sp = torch::sin(prev);
  torch::Tensor step_x = cp * dx + sp * dz, step_z = -sp * dx + cp * dz;
  const torch::Tensor mask = torch::ones_like(theta);
  using torch::indexing::Slice;
  const torch::Tensor first = torch::zeros_like(theta).index_put_({Slice(), 0}, 1.0);
  step_x = step_x * (mask - first);
  step_z = step_z * (mask - first);
  const torch::Tensor gx = step_x.cumsum(1), gz = step_z.cumsum(1);  // [B,T]
  // world = R_y(theta) p + g, with R_y(theta) [x, z] = [cos x + sin z, -sin x + cos z]
  const torch::Tensor c = torch::cos(theta).unsqueeze(-1), s = torch::sin(theta).unsqueeze(-1);
  const torch::Tensor px = facing.select(-1, 0), py = facing.select(-1, 1),
                      pz = facing.select(-1, 2);
  const torch::Tensor wx = c * px + s * pz + gx.unsqueeze(-1);
  const torch::Tensor wz = -s * px + c * pz + gz.unsqueeze(-1);
  return torch::stack({wx, py, wz}, -1);
}

}  // namespace anyrig::tokenizer
