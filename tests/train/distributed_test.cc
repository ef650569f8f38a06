// Data parallelism on c10d/Gloo over loopback: the collectives (two ranks as two threads),
// the faults a user meets (a rank that never joins, one that dies, a port in use, ranks that
// disagree), and through the real `anyrig launch`: 2 processes with global batch B end where
// 1 process with batch B ends, for the tokenizer and the generator, and a run resumes with
// another number of ranks.
#include "train/distributed.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "generator/model.h"
#include "tests/train/child_process.h"
#include "tests/train/train_test_util.h"

namespace anyrig::train {
namespace {

using testing_support::ScopedTempDir;
using Clock = std::chrono::steady_clock;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A socket bound and listening on a free loopback port (held until destroyed).
struct HeldPort {
  int fd = -1, port = 0;
  HeldPort() {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(a);
    if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 && listen(fd, 4) == 0 &&
        getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
      port = ntohs(a.sin_port);
    }
  }
  ~HeldPort() { close(fd); }
};

int FreePort() { return HeldPort().port; }

DistributedOptions Options(int rank, int world, int port, double timeout = 20) {
  DistributedOptions o;
  o.rank = rank;
  o.world_size = world;
  o.master_port = port;
  o.timeout_seconds = timeout;
  return o;
}

TEST(Distributed, ParsesTheMasterAndTorchrunsVariables) {
  DistributedOptions o;
  ASSERT_TRUE(ParseMaster("node0.lan:29400", &o).ok());
  EXPECT_EQ(o.master_addr, "node0.lan");
  EXPECT_EQ(o.master_port, 29400);
  EXPECT_FALSE(ParseMaster("node0", &o).ok());
  EXPECT_FALSE(ParseMaster("node0:99999", &o).ok());
  setenv("WORLD_SIZE", "4", 1);
  setenv("RANK", "3", 1);
  setenv("MASTER_ADDR", "10.0.0.1", 1);
  setenv("MASTER_PORT", "1234", 1);
  auto env = DistributedFromEnvironment({});
  ASSERT_TRUE(env.ok()) << env.status().message();
  EXPECT_EQ(env->world_size, 4);
  EXPECT_EQ(env->rank, 3);
  EXPECT_EQ(env->master_addr, "10.0.0.1");
  EXPECT_EQ(env->master_port, 1234);
  setenv("RANK", "three", 1);
  auto bad = DistributedFromEnvironment({});
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(Contains(bad.status().message(), "RANK")) << bad.status().message();
  for (const char* v : {"WORLD_SIZE", "RANK", "MASTER_ADDR", "MASTER_PORT"}) unsetenv(v);
}

TEST(Distributed, OneRankNeedsNoConnection) {
  auto c = Communicator::Connect(Options(0, 1, 1), "key");
  ASSERT_TRUE(c.ok()) << c.status().message();
  torch::Tensor t = torch::ones({3});
  EXPECT_TRUE((*c)->AllReduceSum({t}).ok());
  EXPECT_TRUE(torch::equal(t, torch::ones({3})));
  auto outside = Communicator::Connect(Options(2, 2, 1), "key");
  ASSERT_FALSE(outside.ok());
  EXPECT_TRUE(Contains(outside.status().message(), "outside the world of 2"));
}

TEST(Distributed, TwoRanksSumGatherAndBroadcast) {
  const int port = FreePort();
  std::vector<std::string> errors(2);
  std::vector<torch::Tensor> sums(2), gathered0(2), gathered1(2), broadcast(2), grads(2);
  std::vector<bool> undefined_stays(2);
  auto rank_main = [&](int rank) {
    auto c = Communicator::Connect(Options(rank, 2, port), "same run");
    if (!c.ok()) {
      errors[rank] = c.status().message();
      return;
    }
    sums[rank] = torch::full({4}, rank + 1.0);
    Status s = (*c)->AllReduceSum({sums[rank]});
    auto rows = (*c)->AllGatherRows(torch::full({rank + 1, 2}, static_cast<float>(rank)));
    if (s.ok() && rows.ok()) {
      gathered0[rank] = (*rows)[0];
      gathered1[rank] = (*rows)[1];
    }
    broadcast[rank] = torch::full({2}, rank == 0 ? 7.0 : -1.0);
    if (s.ok()) s = (*c)->Broadcast({broadcast[rank]});
    // a gradient defined on rank 0 only, and one defined on no rank
    torch::Tensor a = torch::zeros({3}, torch::requires_grad()), b = torch::zeros({2}, torch::requires_grad());
    if (rank == 0) (a * 2).sum().backward();
    if (s.ok()) s = (*c)->AllReduceGradients({a, b});
    grads[rank] = a.grad().defined() ? a.grad().clone() : torch::Tensor();
    undefined_stays[rank] = !b.grad().defined();
    if (!s.ok()) errors[rank] = s.message();
  };
  std::thread r1(rank_main, 1);
  rank_main(0);
  r1.join();
  for (int r = 0; r < 2; ++r) {
    ASSERT_EQ(errors[r], "") << "rank " << r;
    EXPECT_TRUE(torch::equal(sums[r], torch::full({4}, 3.0))) << sums[r];
    EXPECT_EQ(gathered0[r].size(0), 1);
    EXPECT_EQ(gathered1[r].size(0), 2);
    EXPECT_TRUE(torch::equal(gathered1[r], torch::ones({2, 2})));
    EXPECT_TRUE(torch::equal(broadcast[r], torch::full({2}, 7.0)));
    ASSERT_TRUE(grads[r].defined());
    EXPECT_TRUE(torch::equal(grads[r], torch::full({3}, 2.0)));
    EXPECT_TRUE(undefined_stays[r]);
  }
}

TEST(Distributed, ARankThatNeverJoinsIsAnErrorWithinTheTimeout) {
  const auto start = Clock::now();
  auto c = Communicator::Connect(Options(0, 2, FreePort(), 2), "run");
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(Contains(c.status().message(), "rank 1 did not join")) << c.status().message();
  EXPECT_LT(seconds, 30);
  // a rank > 0 whose rank 0 never comes
  auto lonely = Communicator::Connect(Options(1, 2, FreePort(), 2), "run");
  ASSERT_FALSE(lonely.ok());
  EXPECT_TRUE(Contains(lonely.status().message(), "rank 1 of 2")) << lonely.status().message();
}

TEST(Distributed, APortInUseIsAnError) {
  HeldPort held;
  ASSERT_GT(held.port, 0);
  auto c = Communicator::Connect(Options(0, 2, held.port, 2), "run");
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(Contains(c.status().message(), "port in use")) << c.status().message();
}

TEST(Distributed, RanksThatDisagreeAreErrors) {
  for (const bool world_differs : {true, false}) {
    const int port = FreePort();
    std::string e0, e1;
    std::thread other([&] {
      auto c = Communicator::Connect(Options(1, world_differs ? 3 : 2, port, 5),
                                     world_differs ? "run" : "another run");
      if (!c.ok()) e1 = c.status().message();
    });
    auto c = Communicator::Connect(Options(0, 2, port, 5), "run");
    if (!c.ok()) e0 = c.status().message();
    other.join();
    if (world_differs) {
      EXPECT_TRUE(Contains(e0, "rank 1 runs with world size 3, this rank with 2")) << e0;
    } else {
      EXPECT_TRUE(Contains(e0, "runs another training")) << e0;
      // rank 1 sees the same, or rank 0 already gone: an error either way, never a hang
      EXPECT_FALSE(e1.empty());
    }
  }
}

// ---- through `anyrig launch` (real processes)

class LaunchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ANYRIG_REQUIRE_TEXT_ENCODER();
    data_ = dir_.File("data");
    testing_support::CopyExamples(data_, {"fox_walk.bvh", "human_accad_walk.bvh", "human_cmu_walk.bvh"});
    std::ofstream(data_ + "/fox_walk.txt") << "a fox walks\n";
    std::ofstream(data_ + "/human_accad_walk.txt") << "a person walks\n";
    std::ofstream(data_ + "/human_cmu_walk.txt") << "someone walks forward\n";
  }

  // Runs `anyrig ARGS` through the shell; returns the exit code, stderr in *err.
  int Anyrig(const std::string& args, std::string* err = nullptr) {
    const std::string err_path = dir_.File("stderr.txt");
    const int code = testing_support::RunAnyrigToEnd(args + " > /dev/null 2> '" + err_path + "'");
    if (err != nullptr) *err = testing_support::ReadText(err_path);
    return code;
  }

  std::string Tokenizer(const std::string& out, int steps) {
    return "train tokenizer --config '" + testing_support::TinyConfigPath() + "' --data '" + data_ +
           "' --out '" + dir_.File(out) + "' --steps " + std::to_string(steps) +
           " --batch 4 --threads 1 --quiet --seed 3";
  }

  // Largest absolute difference over every parameter and buffer of two tokenizer models.
  double MaxDifference(const std::string& a, const std::string& b) {
    auto ma = testing_support::LoadModel(dir_.File(a) + "/model.h5");
    auto mb = testing_support::LoadModel(dir_.File(b) + "/model.h5");
    if (!ma || !mb) return 1e9;
    const auto ta = testing_support::ModelTensors(*ma), tb = testing_support::ModelTensors(*mb);
    double most = 0;
    for (const auto& [name, t] : ta) {
      most = std::max(most, (t.to(torch::kDouble) - tb.at(name).to(torch::kDouble)).abs().max().item<double>());
    }
    return most;
  }

  ScopedTempDir dir_;
  std::string data_;
};

TEST_F(LaunchTest, TwoProcessesTrainTheTokenizerAsOneDoes) {
  ASSERT_EQ(Anyrig(Tokenizer("one", 4)), 0);
  std::string err;
  ASSERT_EQ(Anyrig("launch --nproc 2 -- anyrig " + Tokenizer("two", 4), &err), 0) << err;
  EXPECT_LT(MaxDifference("one", "two"), 1e-4);
  EXPECT_FALSE(std::filesystem::exists(dir_.File("two/train.rank1.log")) &&
               Contains(testing_support::ReadText(dir_.File("two/train.rank1.log")), "checkpoint step"));
  EXPECT_TRUE(Contains(testing_support::ReadText(dir_.File("two/train.log")), "rank 0 of 2"));
  // resumed with another number of ranks: 2 ranks to step 2, then 1 process to step 4
  ASSERT_EQ(Anyrig("launch --nproc 2 -- anyrig " + Tokenizer("mixed", 2), &err), 0) << err;
  ASSERT_EQ(Anyrig(Tokenizer("mixed", 4) + " --resume", &err), 0) << err;
  EXPECT_LT(MaxDifference("one", "mixed"), 1e-4);
}

TEST_F(LaunchTest, TwoProcessesTrainTheGeneratorAsOneDoes) {
  ASSERT_EQ(Anyrig(Tokenizer("tok", 2)), 0);
  auto generator = [&](const std::string& out) {
    return "train generator --config '" + testing_support::SourceFile("configs/generator/tiny.yaml") +
           "' --tokenizer '" + dir_.File("tok/model.h5") + "' --data '" + data_ + "' --out '" +
           dir_.File(out) + "' --steps 3 --threads 1 --quiet --seed 2";
  };
  std::string err;
  ASSERT_EQ(Anyrig(generator("g1")), 0);
  ASSERT_EQ(Anyrig("launch --nproc 2 -- anyrig " + generator("g2"), &err), 0) << err;
  auto a = generator::LoadGeneratorModel(dir_.File("g1/model.h5"));
  auto b = generator::LoadGeneratorModel(dir_.File("g2/model.h5"));
  ASSERT_TRUE(a.ok() && b.ok());
  auto pb = (*b)->network->named_parameters();
  double most = 0;
  for (const auto& p : (*a)->network->named_parameters()) {
    most = std::max(most, (p.value() - pb[p.key()]).abs().max().item<double>());
  }
  EXPECT_LT(most, 1e-4);
}

TEST_F(LaunchTest, ARankThatDiesStopsTheOthersWithAClearError) {
  const int port = FreePort();
  const std::string command = Tokenizer("dies", 100000) + " --dist-timeout 10";
  auto start_rank = [&](int rank) {
    return testing_support::StartAnyrig(command + " --world-size 2 --rank " +
                                        std::to_string(rank) + " --master 127.0.0.1:" +
                                        std::to_string(port) + " 2> '" +
                                        dir_.File("rank" + std::to_string(rank) + ".err") + "'");
  };
  const pid_t r0 = start_rank(0), r1 = start_rank(1);
  // wait until both train, then kill rank 1
  const std::string log = dir_.File("dies/train.log");
  const bool trained = testing_support::KillWhen(
      r1, [&] { return Contains(testing_support::ReadText(log), "step 3/"); });
  if (!trained) testing_support::KillAndReap(r0);
  ASSERT_TRUE(trained) << testing_support::ReadText(log);
  int s0 = 0;
  if (!testing_support::WaitForExit(r0, std::chrono::seconds(60), &s0)) {
    testing_support::KillAndReap(r0);
    FAIL() << "rank 0 still runs 60 s after rank 1 died";
  }
  EXPECT_TRUE(WIFEXITED(s0) && WEXITSTATUS(s0) == 1);
  const std::string err = testing_support::ReadText(dir_.File("rank0.err"));
  EXPECT_TRUE(Contains(err, "distributed (rank 0 of 2)")) << err;
}

}  // namespace
}  // namespace anyrig::train
