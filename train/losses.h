// Reconstruction losses of the tokenizer (DESIGN.md section 4, after SAME): rotation, root,
// translation and contact channels on normalised features; joint positions through FK on
// the rig, their velocity, foot sliding and ground penetration in the window's world frame;
// smoothness of the output.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>

#include "tokenizer/config.h"
#include "tokenizer/model.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::train {

struct LossTerms {
  torch::Tensor total;                    // weighted sum (with autograd)
  std::map<std::string, double> values;   // each term, unweighted
  double joint_position_error = 0;        // mean facing-frame JP, rig heights
};

// raw [B, T, J, 26] F_m, input [B, T, J, 26] normalised, output [B, T, J, 14] normalised.
LossTerms ReconstructionLoss(const tokenizer::TokenizerModel& model, const torch::Tensor& raw,
                             const torch::Tensor& input, const torch::Tensor& output,
                             const tokenizer::RigTensors& rig);

}  // namespace anyrig::train
