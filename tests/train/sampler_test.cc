// The window sampler: a function of (seed, step); sub-batches of one rig whose windows are
// slices of that rig's clips; data-parallel ranks splitting one stream; the human / creature
// share and species balance; fixed validation windows.
#include "train/sampler.h"

#include <gtest/gtest.h>

#include "tests/train/train_test_util.h"

namespace anyrig::train {
namespace {

using testing_support::AllClips;
using testing_support::ExampleCorpus;
using testing_support::TinyConfig;

// The example corpus with the families and species the folder does not know.
Corpus LabelledCorpus() {
  Corpus c = ExampleCorpus();
  for (CorpusClip& clip : c.clips) {
    const std::string f = clip.file;
    const bool human = f.rfind("human", 0) == 0;
    clip.family = human ? "human" : "creature";
    clip.species = human ? "human" : f.substr(0, f.find('_'));
    c.rigs[clip.rig].family = clip.family;
    c.rigs[clip.rig].species = clip.species;
  }
  return c;
}

// Where in clip `c` the window `w` starts (-1: it is no slice of the clip).
int SliceStart(const CorpusClip& c, const torch::Tensor& w) {
  for (int s = 0; s + w.size(0) <= c.frames(); ++s) {
    if (torch::equal(c.features.narrow(0, s, w.size(0)), w)) return s;
  }
  return -1;
}

TEST(SamplerTest, SubBatchesAreWindowsOfOneRigsClips) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  const tokenizer::TokenizerConfig config = TinyConfig();
  WindowSampler sampler(corpus, AllClips(corpus), config.data, 4);
  for (int64_t step = 0; step < 20; ++step) {
    const std::vector<SubBatch> batches = sampler.Sample(0, step, 5, 2);
    ASSERT_EQ(batches.size(), 2u);
    EXPECT_EQ(batches[0].features.size(0), 3);  // 5 windows over 2 rigs: 3 + 2
    EXPECT_EQ(batches[1].features.size(0), 2);
    for (const SubBatch& sb : batches) {
      ASSERT_EQ(sb.clips.size(), static_cast<size_t>(sb.features.size(0)));
      const int64_t T = sb.features.size(1);
      EXPECT_EQ(T % 4, 0);
      EXPECT_LE(T, config.data.window);
      EXPECT_EQ(sb.features.size(2), corpus.rigs[sb.rig].skeleton.num_joints());
      int shortest = config.data.window;
      for (size_t w = 0; w < sb.clips.size(); ++w) {
        const CorpusClip& clip = corpus.clips[sb.clips[w]];
        EXPECT_EQ(clip.rig, sb.rig);
        EXPECT_GE(SliceStart(clip, sb.features[w]), 0) << clip.file << " step " << step;
        shortest = std::min(shortest, clip.frames());
      }
      // As long as the shortest clip allows, in whole tokens.
      EXPECT_EQ(T, shortest - shortest % 4);
    }
  }
}

TEST(SamplerTest, AFunctionOfSeedAndStep) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  WindowSampler a(corpus, AllClips(corpus), TinyConfig().data, 4);
  WindowSampler b(corpus, AllClips(corpus), TinyConfig().data, 4);
  auto same = [](const std::vector<SubBatch>& x, const std::vector<SubBatch>& y) {
    if (x.size() != y.size()) return false;
    for (size_t i = 0; i < x.size(); ++i) {
      if (x[i].rig != y[i].rig || x[i].clips != y[i].clips ||
          !x[i].features.sizes().equals(y[i].features.sizes()) ||
          !torch::equal(x[i].features, y[i].features)) {
        return false;
      }
    }
    return true;
  };
  // Any order of calls, another sampler object: the same windows.
  const auto late = a.Sample(7, 40, 8, 4);
  for (int64_t s = 0; s < 40; ++s) a.Sample(7, s, 8, 4);
  EXPECT_TRUE(same(a.Sample(7, 40, 8, 4), late));
  EXPECT_TRUE(same(b.Sample(7, 40, 8, 4), late));
  int differ_step = 0, differ_seed = 0;
  for (int64_t s = 0; s < 10; ++s) {
    differ_step += !same(a.Sample(7, s, 8, 4), a.Sample(7, s + 1, 8, 4));
    differ_seed += !same(a.Sample(7, s, 8, 4), a.Sample(8, s, 8, 4));
  }
  EXPECT_GE(differ_step, 9);
  EXPECT_GE(differ_seed, 9);
  EXPECT_NE(StepSeed(1, 2, 3), StepSeed(1, 2, 4));
  EXPECT_NE(StepSeed(1, 2, 3), StepSeed(1, 3, 3));
  EXPECT_NE(StepSeed(1, 2, 3), StepSeed(2, 2, 3));
  EXPECT_EQ(StepSeed(1, 2, 3), StepSeed(1, 2, 3));
}

TEST(SamplerTest, RanksSplitOneStream) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  WindowSampler sampler(corpus, AllClips(corpus), TinyConfig().data, 4);
  const auto cost = [&](const SubBatch& sb) {
    return static_cast<double>(sb.features.size(0)) * sb.features.size(1) *
           corpus.rigs[sb.rig].skeleton.num_joints();
  };
  for (int64_t step = 0; step < 5; ++step) {
    const auto all = sampler.Sample(3, step, 10, 5);
    ASSERT_EQ(all.size(), 5u);
    std::vector<double> costs;
    for (const SubBatch& sb : all) costs.push_back(cost(sb));
    for (int world : {2, 3}) {
      const std::vector<int> owner = BalanceSlots(costs, world);
      std::vector<int> seen(all.size(), 0);
      for (int rank = 0; rank < world; ++rank) {
        const auto mine = sampler.Sample(3, step, 10, 5, rank, world);
        EXPECT_FALSE(mine.empty()) << "every rank has work";
        for (const SubBatch& sb : mine) {
          ASSERT_GE(sb.slot, 0);
          ASSERT_LT(sb.slot, 5);
          const SubBatch& expected = all[sb.slot];
          EXPECT_EQ(owner[sb.slot], rank);
          EXPECT_EQ(sb.rig, expected.rig);
          EXPECT_EQ(sb.clips, expected.clips);
          EXPECT_TRUE(torch::equal(sb.features, expected.features));
          ++seen[sb.slot];
        }
      }
      EXPECT_EQ(seen, std::vector<int>(all.size(), 1)) << "each slot on one rank, world " << world;
    }
  }
}

TEST(SamplerTest, BalanceSlotsGivesTheLargestFirstToTheLeastLoadedRank) {
  // 100-joint and 22-joint rigs: slot 0 alone on one rank, the rest on the other
  EXPECT_EQ(BalanceSlots({100, 22, 22, 22}, 2), (std::vector<int>{0, 1, 1, 1}));
  EXPECT_EQ(BalanceSlots({5, 1, 1, 3}, 2), (std::vector<int>{0, 1, 1, 1}));
  EXPECT_EQ(BalanceSlots({3, 3, 2, 2}, 2), (std::vector<int>{0, 1, 0, 1}));
  EXPECT_EQ(BalanceSlots({1, 2, 3}, 1), (std::vector<int>{0, 0, 0}));
  EXPECT_EQ(BalanceSlots({4, 4, 4}, 3), (std::vector<int>{0, 1, 2}));
  EXPECT_TRUE(BalanceSlots({}, 2).empty());
}

TEST(SamplerTest, CreatureShareAndSpeciesBalance) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus corpus = LabelledCorpus();
  tokenizer::DataConfig data = TinyConfig().data;
  std::map<std::string, int> species;
  int creatures = 0, total = 0;
  for (double share : {0.0, 1.0, 0.5}) {
    data.creature_share = share;
    WindowSampler sampler(corpus, AllClips(corpus), data, 4);
    creatures = total = 0;
    species.clear();
    for (int64_t step = 0; step < 300; ++step) {
      for (const SubBatch& sb : sampler.Sample(1, step, 2, 2)) {
        ++total;
        const bool creature = !corpus.rigs[sb.rig].human();
        creatures += creature;
        if (creature) ++species[corpus.rigs[sb.rig].species];
      }
    }
    if (share == 0.0) {
      EXPECT_EQ(creatures, 0);
    } else if (share == 1.0) {
      EXPECT_EQ(creatures, total);
    }
  }
  EXPECT_NEAR(creatures / static_cast<double>(total), 0.5, 0.07);
  // Species uniformly, however long their clips: fox, snake, spider and T-rex alike.
  ASSERT_EQ(species.size(), 4u);
  for (const auto& [name, n] : species)
    EXPECT_NEAR(n / static_cast<double>(creatures), 0.25, 0.07) << name;
}

TEST(SamplerTest, HumansByTheirMinutesOfMotion) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus corpus = LabelledCorpus();
  tokenizer::DataConfig data = TinyConfig().data;
  data.creature_share = 0;
  WindowSampler sampler(corpus, AllClips(corpus), data, 4);
  std::map<int, int> draws;
  double frames = 0;
  std::map<int, double> rig_frames;
  for (const CorpusClip& c : corpus.clips) {
    if (c.family == "human") {
      rig_frames[c.rig] += c.frames();
      frames += c.frames();
    }
  }
  const int steps = 1500;
  for (int64_t step = 0; step < steps; ++step) ++draws[sampler.Sample(2, step, 1, 1)[0].rig];
  ASSERT_EQ(draws.size(), 3u);
  for (const auto& [rig, n] : draws) {
    EXPECT_NEAR(n / static_cast<double>(steps), rig_frames[rig] / frames, 0.05) << rig;
  }
}

TEST(SamplerTest, FixedWindowsAreTheStartOfEachClip) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  WindowSampler sampler(corpus, AllClips(corpus), TinyConfig().data, 4);
  const auto fixed = sampler.Fixed(100);
  size_t windows = 0;
  for (const SubBatch& sb : fixed) {
    for (size_t w = 0; w < sb.clips.size(); ++w) {
      const CorpusClip& clip = corpus.clips[sb.clips[w]];
      EXPECT_EQ(clip.rig, sb.rig);
      EXPECT_TRUE(torch::equal(sb.features[w], clip.features.narrow(0, 0, sb.features.size(1))));
      const int length = std::min(16, clip.frames());
      EXPECT_EQ(sb.features.size(1), length - length % 4);
    }
    windows += sb.clips.size();
  }
  EXPECT_EQ(windows, corpus.clips.size());
  // At most `max_clips`, spread over the list; the same every time.
  const auto three = sampler.Fixed(3);
  size_t n = 0;
  for (const SubBatch& sb : three) n += sb.clips.size();
  EXPECT_EQ(n, 3u);
  const auto again = sampler.Fixed(3);
  ASSERT_EQ(again.size(), three.size());
  for (size_t i = 0; i < three.size(); ++i) EXPECT_EQ(again[i].clips, three[i].clips);
}

TEST(SamplerTest, OnlyTheGivenClipsAreDrawn) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  const std::vector<int> allowed = {1, 4};
  WindowSampler sampler(corpus, allowed, TinyConfig().data, 4);
  for (int64_t step = 0; step < 30; ++step) {
    for (const SubBatch& sb : sampler.Sample(0, step, 4, 2)) {
      for (int c : sb.clips) EXPECT_TRUE(c == 1 || c == 4) << c;
    }
  }
}

}  // namespace
}  // namespace anyrig::train
