#include "train/text_motion_evaluator.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <random>

#include "train/adam.h"
#include "train/sampler.h"

namespace anyrig::train {

namespace F = torch::nn::functional;

TextMotionEvaluator::TextMotionEvaluator(const pipeline::MotionCodec& codec,
                                         const EvaluatorOptions& o)
    : codec_(codec), options_(o) {
  torch::manual_seed(o.seed);
  const int latent = codec.model().config().bottleneck.latent_dim;
  motion_in_ = torch::nn::Sequential(torch::nn::Linear(latent, o.width), torch::nn::GELU());
  motion_stack_ = generator::TransformerStack(o.width, 4, 2, 2, 0.1);
  motion_out_ = torch::nn::Linear(o.width, o.embedding);
  text_net_ = torch::nn::Sequential(torch::nn::Linear(512, o.width), torch::nn::GELU(),
                                    torch::nn::Linear(o.width, o.embedding));
  for (auto* m : std::vector<torch::nn::Module*>{motion_in_.ptr().get(), motion_stack_.ptr().get(),
                                                 motion_out_.ptr().get(), text_net_.ptr().get()}) {
    for (const auto& p : m->parameters()) parameters_.push_back(p);
  }
}

torch::Tensor TextMotionEvaluator::Latents(const std::vector<torch::Tensor>& tokens,
                                           torch::Tensor* pad) {
  const int Q = codec_.model().config().bottleneck.layers;
  int64_t S = 1;
  for (const auto& t : tokens) S = std::max<int64_t>(S, t.size(0));
  const int64_t B = static_cast<int64_t>(tokens.size());
  torch::Tensor ids = torch::zeros({B, S, Q}, torch::kLong);
  *pad = torch::ones({B, S}, torch::kBool);
  for (int64_t b = 0; b < B; ++b) {
    const int64_t n = tokens[b].size(0);
    ids[b].narrow(0, 0, n).copy_(tokens[b].to(torch::kLong));
    pad->select(0, b).narrow(0, 0, n).fill_(false);
  }
  return codec_.TokenLatents(ids.view({B * S, Q})).view({B, S, -1});
}

torch::Tensor TextMotionEvaluator::EmbedMotion(const std::vector<torch::Tensor>& tokens) {
  torch::Tensor pad;
  const torch::Tensor z = Latents(tokens, &pad);
  torch::Tensor h = motion_stack_(motion_in_->forward(z), pad);
  const torch::Tensor keep = (~pad).unsqueeze(2).to(torch::kFloat);
  h = (h * keep).sum(1) / keep.sum(1).clamp_min(1);
  return F::normalize(motion_out_(h), F::NormalizeFuncOptions().dim(1));
}

torch::Tensor TextMotionEvaluator::EmbedText(const torch::Tensor& text) {
  return F::normalize(text_net_->forward(text), F::NormalizeFuncOptions().dim(1));
}

std::unique_ptr<TextMotionEvaluator> TextMotionEvaluator::Train(const TokenCorpus& corpus,
                                                                const pipeline::MotionCodec& codec,
                                                                const EvaluatorOptions& o,
                                                                std::ostream& log) {
  std::unique_ptr<TextMotionEvaluator> e(new TextMotionEvaluator(codec, o));
  std::vector<int> items;
  for (size_t i = 0; i < corpus.sequences.size(); ++i) {
    if (corpus.sequences[i].split == "train" && !corpus.sequences[i].captions.empty()) {
      items.push_back(static_cast<int>(i));
    }
  }
  torch::OrderedDict<std::string, torch::Tensor> named;
  for (size_t k = 0; k < e->parameters_.size(); ++k) named.insert(std::to_string(k), e->parameters_[k]);
  Adam adam(named, 0.9, 0.99);
  e->motion_stack_->train();
  double acc = 0;
  for (int step = 0; step < o.steps; ++step) {
    std::mt19937_64 rng(StepSeed(o.seed, step, 21));
    std::vector<torch::Tensor> motions;
    std::vector<torch::Tensor> texts;
    std::vector<int> caption_ids;
    for (int b = 0; b < o.batch; ++b) {
      const TokenSequence& s = corpus.sequences[items[rng() % items.size()]];
      const int64_t n = s.tokens.size(0);
      const int64_t len = std::min<int64_t>(n, o.crop_tokens);
      const int64_t start = n > len ? static_cast<int64_t>(rng() % (n - len + 1)) : 0;
      motions.push_back(s.tokens.narrow(0, start, len));
      caption_ids.push_back(s.captions[rng() % s.captions.size()]);
      texts.push_back(corpus.text[caption_ids.back()]);
    }
    torch::manual_seed(StepSeed(o.seed, step, 22));
    const torch::Tensor m = e->EmbedMotion(motions), t = e->EmbedText(torch::stack(texts));
    // Captions repeat ("a person walks"): another pair with the same caption is no negative.
    const torch::Tensor ids = torch::tensor(caption_ids, torch::kLong);
    const torch::Tensor same = (ids.unsqueeze(0) == ids.unsqueeze(1)) &
                               ~torch::eye(o.batch, torch::kBool);
    const torch::Tensor logits = (torch::matmul(m, t.t()) / o.temperature).masked_fill(same, -1e9);
    const torch::Tensor target = torch::arange(o.batch, torch::kLong);
    const torch::Tensor loss = 0.5 * (F::cross_entropy(logits, target) +
                                      F::cross_entropy(logits.t(), target));
    adam.ZeroGrad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(adam.params(), 1.0);
    adam.Step(WarmupDecayRate(o.lr, 100, 0.5, 0.05, step), step);
    acc += (logits.argmax(1) == target).to(torch::kFloat).mean().item<double>();
    if ((step + 1) % 250 == 0) {
      log << "evaluator step " << step + 1 << "/" << o.steps << " loss " << loss.item<double>()
          << " batch top-1 " << acc / 250 << "\n" << std::flush;
      acc = 0;
    }
  }
  e->motion_stack_->eval();
  return e;
}

double FrechetDistance(const torch::Tensor& a, const torch::Tensor& b) {
  auto stats = [](const torch::Tensor& x, Eigen::VectorXd* mu, Eigen::MatrixXd* cov) {
    const torch::Tensor d = x.to(torch::kDouble).contiguous();
    const int64_t n = d.size(0), k = d.size(1);
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> m(
        d.data_ptr<double>(), n, k);
    *mu = m.colwise().mean();
    const Eigen::MatrixXd c = m.rowwise() - mu->transpose();
    *cov = c.transpose() * c / std::max<int64_t>(1, n - 1);
  };
  Eigen::VectorXd mu1, mu2;
  Eigen::MatrixXd c1, c2;
  stats(a, &mu1, &c1);
  stats(b, &mu2, &c2);
  // Tr sqrt(C1 C2) = Tr sqrt(S C2 S) with S = C1^(1/2), both symmetric positive semi-definite.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e1(c1);
  const Eigen::MatrixXd s = e1.eigenvectors() *
                            e1.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() *
                            e1.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e2(s * c2 * s);
  const double tr_sqrt = e2.eigenvalues().cwiseMax(0).cwiseSqrt().sum();
  return (mu1 - mu2).squaredNorm() + c1.trace() + c2.trace() - 2 * tr_sqrt;
}

GenerationScores ScoreMotions(TextMotionEvaluator& ev, const std::vector<torch::Tensor>& motions,
                              const torch::Tensor& text, const std::vector<torch::Tensor>& real,
                              uint64_t seed) {
  torch::NoGradGuard no_grad;
  const torch::Tensor m = ev.EmbedMotion(motions), t = ev.EmbedText(text);
  const int64_t N = m.size(0);
  GenerationScores s;
  std::mt19937_64 rng(seed);
  const int pool = static_cast<int>(std::min<int64_t>(32, N));
  // every motion-text distance once, read through an accessor (not a tensor op per pair)
  const torch::Tensor dist = torch::cdist(m.unsqueeze(0), t.unsqueeze(0)).squeeze(0);
  const torch::Tensor self = torch::cdist(m.unsqueeze(0), m.unsqueeze(0)).squeeze(0);
  const auto d = dist.accessor<float, 2>();
  const auto dm = self.accessor<float, 2>();
  for (int64_t i = 0; i < N; ++i) {
    std::vector<int64_t> others;
    for (int64_t j = 0; j < N; ++j) {
      if (j != i) others.push_back(j);
    }
    std::shuffle(others.begin(), others.end(), rng);
    const double own = d[i][i];
    int better = 0;
    for (int k = 0; k + 1 < pool; ++k) {
      if (d[i][others[k]] < own) ++better;
    }
    s.r1 += better < 1;
    s.r2 += better < 2;
    s.r3 += better < 3;
    s.mm_dist += own;
  }
  s.r1 /= N, s.r2 /= N, s.r3 /= N, s.mm_dist /= N;
  const int pairs = 300;
  for (int k = 0; k < pairs; ++k) {
    const int64_t a = rng() % N, b = rng() % N;
    s.diversity += dm[a][b] / pairs;
  }
  s.fid = FrechetDistance(ev.EmbedMotion(real), m);
  return s;
}

}  // namespace anyrig::train
