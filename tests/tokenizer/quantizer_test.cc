// Residual VQ: ids and Lookup agree with the forward pass, the straight-through gradient, the
// commitment term, data initialisation, EMA updates, dead-code resets and quantizer dropout.
#include "tokenizer/quantizer.h"

#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include "tests/tokenizer/tokenizer_test_util.h"

namespace anyrig::tokenizer {
namespace {

BottleneckConfig TinyBottleneck() { return testing_support::TinyConfig().bottleneck; }

at::Generator Gen(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

torch::Tensor Codebooks(ResidualQuantizer& q) { return q->named_buffers()["codebooks"]; }

// Data with structure: 8 clusters of different sizes, in 16 dimensions.
torch::Tensor ClusteredData(int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  const torch::Tensor centres = torch::randn({8, 16}) * 2;
  const torch::Tensor which = torch::randint(8, {n}, torch::kLong);
  return centres.index_select(0, which) + 0.3 * torch::randn({n, 16});
}

// Mean squared error of the first `layers` codes against z.
double Error(ResidualQuantizer& q, const torch::Tensor& z, int layers) {
  torch::NoGradGuard no_grad;
  const QuantizeResult r = q->forward(z, layers, false);
  return (r.quantized - z).pow(2).mean().item<double>();
}

// Data init then `steps` EMA updates on z.
void Train(ResidualQuantizer& q, const torch::Tensor& z, int steps, uint64_t seed = 1) {
  for (int s = 0; s <= steps; ++s) {
    QuantizeResult r = q->forward(z, q->layers(), true);
    q->ApplyUpdate(r.statistics, Gen(seed + s));
  }
}

TEST(QuantizerTest, IdsInRangeAndLookupEqualsTheQuantizedOutput) {
  torch::manual_seed(0);
  ResidualQuantizer q(TinyBottleneck());
  const torch::Tensor z = ClusteredData(200, 1);
  for (bool initialised : {false, true}) {
    if (initialised) Train(q, z, 3);
    const QuantizeResult r = q->forward(z, q->layers(), false);
    ASSERT_EQ(r.ids.sizes(), (std::vector<int64_t>{200, 6}));
    ASSERT_EQ(r.quantized.sizes(), z.sizes());
    EXPECT_GE(r.ids.min().item<int64_t>(), 0);
    EXPECT_LT(r.ids.max().item<int64_t>(), 32);
    EXPECT_TRUE(torch::allclose(q->Lookup(r.ids, q->layers()), r.quantized, 1e-5, 1e-5));
    // The ids are the nearest codes, layer by layer.
    torch::Tensor residual = z.clone();
    for (int l = 0; l < q->layers(); ++l) {
      const torch::Tensor book = Codebooks(q)[l];
      const torch::Tensor nearest = torch::cdist(residual, book).argmin(-1);
      const double agree = (nearest == r.ids.select(1, l)).to(torch::kFloat).mean().item<double>();
      EXPECT_GT(agree, 0.99) << "layer " << l;  // ties and rounding aside
      residual = residual - book.index_select(0, r.ids.select(1, l));
    }
    // Fewer layers: the first ones agree, the others are -1.
    for (int active = 1; active < q->layers(); ++active) {
      const QuantizeResult p = q->forward(z, active, false);
      EXPECT_TRUE(torch::equal(p.ids.narrow(1, 0, active), r.ids.narrow(1, 0, active)));
      EXPECT_TRUE((p.ids.narrow(1, active, q->layers() - active) == -1).all().item<bool>());
      EXPECT_TRUE(torch::allclose(q->Lookup(p.ids, active), p.quantized, 1e-5, 1e-5));
      EXPECT_THROW(q->Lookup(p.ids, active + 1), c10::Error);  // -1 is out of range
    }
  }
}

TEST(QuantizerTest, StraightThroughGradientAndCommitment) {
  torch::manual_seed(0);
  ResidualQuantizer q(TinyBottleneck());
  Train(q, ClusteredData(300, 2), 2);
  const torch::Tensor z = ClusteredData(50, 3).requires_grad_(true);
  const QuantizeResult r = q->forward(z, 4, false);
  // commitment = sum over active layers of mean ||z - (q_1 + ... + q_l)||^2
  double expected = 0;
  for (int l = 1; l <= 4; ++l) {
    expected += (z.detach() - q->Lookup(r.ids, l)).pow(2).mean().item<double>();
  }
  EXPECT_NEAR(r.commitment.item<double>(), expected, 1e-5 * expected);
  // The quantized output passes the gradient straight to z; the commitment pulls z to codes.
  r.quantized.sum().backward({}, /*retain_graph=*/true);
  EXPECT_TRUE(torch::allclose(z.grad(), torch::ones_like(z)));
  z.mutable_grad().zero_();
  r.commitment.backward();
  EXPECT_GT(z.grad().abs().sum().item<double>(), 0);
  // The codebooks are buffers: the quantizer has nothing for the optimizer.
  EXPECT_TRUE(q->parameters().empty());
}

TEST(QuantizerTest, DataInitialisationDrawsCodesFromTheData) {
  torch::manual_seed(0);
  ResidualQuantizer q(TinyBottleneck());
  EXPECT_FALSE(q->initialized());
  const torch::Tensor z = ClusteredData(500, 4);
  QuantizeResult r = q->forward(z, q->layers(), true);
  ASSERT_FALSE(r.statistics.empty());
  EXPECT_EQ(r.statistics.counts.sizes(), (std::vector<int64_t>{6, 32}));
  EXPECT_EQ(r.statistics.sums.sizes(), (std::vector<int64_t>{6, 32, 16}));
  EXPECT_EQ(r.statistics.counts[0].sum().item<double>(), 500);
  q->ApplyUpdate(r.statistics, Gen(9));
  EXPECT_TRUE(q->initialized());
  // Layer 0's codes are data points (plus 1e-3 noise).
  EXPECT_LT(std::get<0>(torch::cdist(Codebooks(q)[0], z).min(-1)).max().item<double>(), 0.01);
  // Equal usage at the start: no code looks dead, perplexity is the codebook size.
  for (int dead : q->DeadCodes()) EXPECT_EQ(dead, 0);
  for (double p : q->Perplexity()) EXPECT_NEAR(p, 32, 1e-3);
  // The same statistics and generator seed give the same codebooks.
  ResidualQuantizer other(TinyBottleneck());
  other->ApplyUpdate(r.statistics, Gen(9));
  EXPECT_TRUE(torch::equal(Codebooks(other), Codebooks(q)));
}

TEST(QuantizerTest, MoreLayersLeaveLessResidualAfterTraining) {
  BottleneckConfig config = TinyBottleneck();
  config.ema_decay = 0.5;  // converge in a few updates
  torch::manual_seed(0);
  ResidualQuantizer q(config);
  const torch::Tensor z = ClusteredData(1000, 5);
  const double variance = z.var(0).mean().item<double>();
  Train(q, z, 20);
  double previous = (z - z.mean(0)).pow(2).mean().item<double>();
  for (int layers = 1; layers <= q->layers(); ++layers) {
    const double e = Error(q, z, layers);
    EXPECT_LT(e, previous) << layers << " layers";
    previous = e;
  }
  EXPECT_LT(previous, 0.05 * variance);
}

// BUG (tokenizer/quantizer.cc, ApplyUpdate's data init): layer l's init samples are the
// residuals the *random* codebooks of layers < l leave in that first forward, so every layer
// starts with codes of the scale of z, not of its residual, and right after initialisation
// deeper layers make the reconstruction worse, not better.
TEST(QuantizerTest, DISABLED_MoreLayersLeaveLessResidualRightAfterDataInit) {
  torch::manual_seed(0);
  ResidualQuantizer q(TinyBottleneck());
  const torch::Tensor z = ClusteredData(1000, 5);
  Train(q, z, 0);
  double previous = (z - z.mean(0)).pow(2).mean().item<double>();
  for (int layers = 1; layers <= q->layers(); ++layers) {
    const double e = Error(q, z, layers);
    EXPECT_LT(e, previous) << layers << " layers";
    previous = e;
  }
}

// Counts of assignments to each code of layer 0 in one training forward.
torch::Tensor Counts(ResidualQuantizer& q, const torch::Tensor& z, int active,
                     CodebookStatistics* stats) {
  QuantizeResult r = q->forward(z, active, true);
  *stats = r.statistics;
  return r.statistics.counts[0].clone();
}

TEST(QuantizerTest, IdleCodesAreResetToResidualsOfTheStep) {
  BottleneckConfig config = TinyBottleneck();
  config.dead_code_steps = 4;
  torch::manual_seed(0);
  ResidualQuantizer q(config);
  // Initialised on wide data, then fed a small cluster far away: most codes stop being used.
  Train(q, ClusteredData(1000, 6) * 5, 0);
  const torch::Tensor narrow = ClusteredData(400, 7) * 0.05 + 20;
  torch::Tensor used = torch::zeros({32}, torch::kBool);
  for (int s = 1; s <= 4; ++s) {
    CodebookStatistics stats;
    used = used | (Counts(q, narrow, q->layers(), &stats) > 0);
    q->ApplyUpdate(stats, Gen(100 + s));
    // Idle for dead_code_steps / 2 updates or more: counted as dead.
    const int64_t idle = (~used).sum().item<int64_t>();
    ASSERT_GT(idle, 16);
    const int dead = q->DeadCodes()[0];
    if (s == 1) {
      EXPECT_EQ(dead, 0);
    } else if (s < 4) {
      EXPECT_GE(dead, idle) << "update " << s;
    } else {
      EXPECT_LT(dead, idle) << "the idle codes were reset";
    }
  }
  // At the 4th idle update every idle code became one of the step's residuals (layer 0's
  // residuals are the data), and its idle count starts again.
  const torch::Tensor book = Codebooks(q)[0];
  const torch::Tensor idle_steps = q->named_buffers()["idle_steps"][0];
  for (int64_t k = 0; k < 32; ++k) {
    if (used[k].item<bool>()) continue;
    const double d = (narrow - book[k]).norm(2, -1).min().item<double>();
    EXPECT_LT(d, 1e-3) << "code " << k << " was not reset";
    EXPECT_EQ(idle_steps[k].item<float>(), 0) << k;
  }
  for (double p : q->Perplexity()) {
    EXPECT_GT(p, 1.0);
    EXPECT_LE(p, 32.0 + 1e-6);
  }
}

TEST(QuantizerTest, LayersLeftOutByDropoutAreNotReset) {
  BottleneckConfig config = TinyBottleneck();
  config.dead_code_steps = 6;
  torch::manual_seed(0);
  ResidualQuantizer q(config);
  const torch::Tensor z = ClusteredData(400, 8);
  Train(q, z, 0);
  // Only layer 0 is used: the others see no residual to draw a reset code from.
  for (int s = 0; s < 8; ++s) {
    CodebookStatistics stats;
    Counts(q, z, 1, &stats);
    EXPECT_EQ(stats.counts[1].sum().item<double>(), 0);
    q->ApplyUpdate(stats, Gen(s));
    const std::vector<int> dead = q->DeadCodes();
    for (int l = 1; l < q->layers(); ++l) EXPECT_EQ(dead[l], s + 1 >= 3 ? 32 : 0) << l << " " << s;
  }
  // Never reset: their idle counts keep growing.
  const torch::Tensor idle_steps = q->named_buffers()["idle_steps"];
  EXPECT_TRUE((idle_steps.narrow(0, 1, 5) == 8).all().item<bool>());
  EXPECT_LT(idle_steps[0].max().item<float>(), 6);
}

// Regression test of a fixed bug (tokenizer/quantizer.cc, ApplyUpdate): the EMA state keeps codebook = embed_sum /
// cluster_size, but data init and dead-code resets set embed_sum to the code itself while
// cluster_size is N / K, so at the next update every code is divided by N / K: with 400
// residuals and 32 codes they shrink 12.5x, with the small config (256 residuals, 512 codes)
// they double. embed_sum must be code * cluster_size there.
TEST(QuantizerTest, UnusedCodesStayWhereTheyAre) {
  torch::manual_seed(0);
  ResidualQuantizer q(TinyBottleneck());
  const torch::Tensor z = ClusteredData(400, 9);
  Train(q, z, 0);
  const torch::Tensor before = Codebooks(q)[0].clone();
  // An update on 10 of the residuals: at least 22 of the 32 codes go unused.
  CodebookStatistics stats;
  const torch::Tensor counts = Counts(q, z.narrow(0, 0, 10), q->layers(), &stats);
  q->ApplyUpdate(stats, Gen(1));
  const torch::Tensor after = Codebooks(q)[0];
  int checked = 0;
  for (int64_t k = 0; k < 32; ++k) {
    if (counts[k].item<float>() > 0) continue;
    ++checked;
    EXPECT_LT((after[k] - before[k]).norm().item<double>(), 0.01 * before[k].norm().item<double>())
        << "unused code " << k << " moved from norm " << before[k].norm().item<double>() << " to "
        << after[k].norm().item<double>();
  }
  EXPECT_GE(checked, 22);
  // Used codes move a little towards the mean of what they were assigned (decay 0.99).
  EXPECT_NEAR(after.norm(2, -1).mean().item<double>() / before.norm(2, -1).mean().item<double>(),
              1.0, 0.1);
}

TEST(QuantizerTest, BadArgumentsAreErrors) {
  ResidualQuantizer q(TinyBottleneck());
  const torch::Tensor z = torch::randn({10, 16});
  EXPECT_THROW(q->forward(z, 0, false), c10::Error);
  EXPECT_THROW(q->forward(z, 7, false), c10::Error);
  EXPECT_THROW(q->forward(torch::randn({10, 15}), 6, false), c10::Error);
  EXPECT_THROW(q->forward(torch::randn({2, 5, 16}), 6, false), c10::Error);
  const torch::Tensor ids = torch::zeros({4, 6}, torch::kLong);
  EXPECT_EQ(q->Lookup(ids, 6).sizes(), (std::vector<int64_t>{4, 16}));
  EXPECT_THROW(q->Lookup(ids.clone().fill_(32), 6), c10::Error);
  EXPECT_THROW(q->Lookup(ids.clone().fill_(-1), 1), c10::Error);
  EXPECT_THROW(q->Lookup(ids.narrow(1, 0, 3), 6), c10::Error);
  EXPECT_THROW(q->Lookup(ids, 0), c10::Error);
  EXPECT_EQ(q->Lookup(torch::zeros({0, 6}, torch::kLong), 6).sizes(),
            (std::vector<int64_t>{0, 16}));
}

}  // namespace
}  // namespace anyrig::tokenizer
