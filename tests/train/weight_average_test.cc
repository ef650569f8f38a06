// The weight average of a run: its update rule, swapping it in and back, and its checkpoint
// entries.
#include "train/weight_average.h"

#include <gtest/gtest.h>

namespace anyrig::train {
namespace {

// Two named parameters, as a network gives them.
struct Params {
  torch::Tensor a = torch::tensor({1.0f, 2.0f}), b = torch::tensor({{4.0f}});
  torch::OrderedDict<std::string, torch::Tensor> named() {
    torch::OrderedDict<std::string, torch::Tensor> d;
    d.insert("block.a", a);
    d.insert("b", b);
    return d;
  }
};

TEST(WeightAverageTest, MovesTowardTheWeightsByOneMinusTheDecayPerUpdate) {
  Params p;
  WeightAverage average(p.named(), 0.75);
  ASSERT_TRUE(average.enabled());
  p.a.fill_(5.0f);  // an optimizer step
  average.Update();
  p.a.fill_(9.0f);
  average.Update();
  {
    WeightAverage::Swapped swapped = average.SwapIn();
    // 1 -> 1 + 0.25 (5 - 1) = 2 -> 2 + 0.25 (9 - 2) = 3.75; 2 -> 2.75 -> 4.3125
    EXPECT_FLOAT_EQ(p.a[0].item<float>(), 3.75f);
    EXPECT_FLOAT_EQ(p.a[1].item<float>(), 4.3125f);
    EXPECT_FLOAT_EQ(p.b[0][0].item<float>(), 4.0f);  // never changed
  }
  EXPECT_FLOAT_EQ(p.a[0].item<float>(), 9.0f);  // the raw weights are back
  EXPECT_FLOAT_EQ(p.a[1].item<float>(), 9.0f);
}

TEST(WeightAverageTest, DecayZeroIsOff) {
  Params p;
  WeightAverage average(p.named(), 0.0);
  EXPECT_FALSE(average.enabled());
  p.a.fill_(5.0f);
  average.Update();
  tokenizer::TrainingState state;
  average.Save(&state);
  EXPECT_TRUE(state.tensors.empty());
  WeightAverage::Swapped swapped = average.SwapIn();
  EXPECT_FLOAT_EQ(p.a[0].item<float>(), 5.0f);
}

TEST(WeightAverageTest, CheckpointEntriesRoundTripAndMissingOnesStartAtTheWeights) {
  Params p;
  WeightAverage average(p.named(), 0.5);
  p.a.fill_(3.0f);
  average.Update();  // a = {2, 2.5}
  tokenizer::TrainingState state;
  average.Save(&state);
  ASSERT_EQ(state.tensors.size(), 2u);
  ASSERT_TRUE(state.tensors.count("average/block.a"));
  // The file stores "block.a" as block/a; Load reads that form.
  tokenizer::TrainingState from_file;
  from_file.tensors["average/block/a"] = state.tensors.at("average/block.a").clone();
  from_file.tensors["average/b"] = state.tensors.at("average/b").clone();
  Params q;
  WeightAverage loaded(q.named(), 0.5);
  ASSERT_TRUE(loaded.Load(from_file).ok());
  {
    WeightAverage::Swapped swapped = loaded.SwapIn();
    EXPECT_FLOAT_EQ(q.a[0].item<float>(), 2.0f);
    EXPECT_FLOAT_EQ(q.a[1].item<float>(), 2.5f);
  }
  // A checkpoint of a run without an average: the average starts at the weights.
  Params r;
  r.a.fill_(7.0f);
  WeightAverage fresh(r.named(), 0.5);
  r.a.fill_(8.0f);
  ASSERT_TRUE(fresh.Load(tokenizer::TrainingState{}).ok());
  {
    WeightAverage::Swapped swapped = fresh.SwapIn();
    EXPECT_FLOAT_EQ(r.a[0].item<float>(), 8.0f);
  }
  // A mis-shaped entry is an error naming the parameter.
  from_file.tensors["average/b"] = torch::zeros({3});
  const Status s = loaded.Load(from_file);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("weight average of 'b' is mis-shaped"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace anyrig::train
