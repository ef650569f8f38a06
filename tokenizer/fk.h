// Differentiable forward kinematics of the 14-D output features (skeleton/features.h) on a
// canonical rig, in LibTorch: what the position, velocity, sliding and ground losses see.
#pragma once

#include <torch/torch.h>

#include "tokenizer/rig_tensors.h"

namespace anyrig::tokenizer {

// [..., 6] (first two matrix columns, column-major) -> [..., 3, 3] by Gram-Schmidt.
torch::Tensor SixDToMatrix(const torch::Tensor& six);

// Joint positions in each frame's facing frame, [B, T, J, 3], from denormalised output
// features [B, T, J, 14]: root at (0, r3, 0) with rotation q_root (heading removed), every
// other joint at parent + R_parent (offset + t).
torch::Tensor FacingPositions(const torch::Tensor& output, const RigTensors& rig);

// Facing-frame positions [B, T, J, 3] -> world positions of the window, integrating the
// root's heading change r0 and ground displacement (r1, r2) from frame 0 at the origin
// (heading 0), as OutputToMotion does. `root_r` is [B, T, 4] denormalised.
torch::Tensor WorldPositions(const torch::Tensor& facing, const torch::Tensor& root_r);

}  // namespace anyrig::tokenizer
