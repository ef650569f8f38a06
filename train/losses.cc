#include "train/losses.h"

#include "skeleton/features.h"
#include "tokenizer/fk.h"

namespace anyrig::train {

using torch::indexing::Slice;

LossTerms ReconstructionLoss(const tokenizer::TokenizerModel& model, const torch::Tensor& raw,
                             const torch::Tensor& input, const torch::Tensor& output,
                             const tokenizer::RigTensors& rig) {
  const tokenizer::LossConfig& w = model.config().loss;
  const double fps = model.config().data.fps;
  const int64_t T = output.size(1);
  const torch::Tensor target = tokenizer::TokenizerModel::TargetFromInput(input);
  LossTerms terms;
  std::map<std::string, torch::Tensor> parts;

  parts["rotation"] = (output.narrow(-1, kOutputQ, 6) - target.narrow(-1, kOutputQ, 6)).pow(2).mean();
  const torch::Tensor root_out = output.select(2, 0).narrow(-1, kOutputR, 4);
  const torch::Tensor root_tgt = target.select(2, 0).narrow(-1, kOutputR, 4);
  parts["root"] = (root_out - root_tgt).pow(2).mean();
  const torch::Tensor anim = rig.animated.view({1, 1, -1, 1});
  const double carried = rig.animated.sum().item<double>();
  parts["translation"] =
      carried > 0 ? ((output.narrow(-1, kOutputT, 3) - target.narrow(-1, kOutputT, 3)).pow(2) * anim)
                            .sum() /
                        (carried * output.size(0) * T * 3)
                  : torch::zeros({});
  parts["contact"] = (output.narrow(-1, kOutputC, 1) - target.narrow(-1, kOutputC, 1)).pow(2).mean();

  const torch::Tensor denorm = model.DenormalizeOutput(output, rig);
  const torch::Tensor pos = tokenizer::FacingPositions(denorm, rig);  // [B,T,J,3]
  const torch::Tensor pos_tgt = raw.narrow(-1, kFeatureX, 3);
  const torch::Tensor diff = pos - pos_tgt;
  parts["position"] = diff.pow(2).mean();
  {
    torch::NoGradGuard no_grad;
    terms.joint_position_error = diff.norm(2, -1).mean().item<double>();
  }
  if (T > 1) {
    const torch::Tensor v = (pos.narrow(1, 1, T - 1) - pos.narrow(1, 0, T - 1)) * fps;
    const torch::Tensor vt = (pos_tgt.narrow(1, 1, T - 1) - pos_tgt.narrow(1, 0, T - 1)) * fps;
    parts["velocity"] = (v - vt).pow(2).mean();
    const torch::Tensor world = tokenizer::WorldPositions(pos, denorm.select(2, 0).narrow(-1, kOutputR, 4));
    const torch::Tensor wv = (world.narrow(1, 1, T - 1) - world.narrow(1, 0, T - 1)) * fps;
    const torch::Tensor contact = raw.narrow(1, 1, T - 1).select(-1, kFeatureC);  // [B,T-1,J]
    parts["foot_slide"] = (wv.pow(2).sum(-1) * contact).sum() / (contact.sum() + 1.0);
  } else {
    parts["velocity"] = torch::zeros({});
    parts["foot_slide"] = torch::zeros({});
  }
  parts["ground"] = torch::relu(-pos.select(-1, 1)).mean();
  parts["smooth"] = T > 2 ? (output.narrow(1, 2, T - 2) - 2 * output.narrow(1, 1, T - 2) +
                             output.narrow(1, 0, T - 2))
                                .pow(2)
                                .mean()
                          : torch::zeros({});

  const std::map<std::string, double> weight = {
      {"rotation", w.rotation}, {"root", w.root},         {"translation", w.translation},
      {"contact", w.contact},   {"position", w.position}, {"velocity", w.velocity},
      {"foot_slide", w.foot_slide}, {"ground", w.ground}, {"smooth", w.smooth}};
  terms.total = torch::zeros({});
  for (const auto& [name, value] : parts) {
    terms.total = terms.total + weight.at(name) * value;
    terms.values[name] = value.item<double>();
  }
  return terms;
}

}  // namespace anyrig::train
