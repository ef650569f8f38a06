// Data-parallel training across processes and machines (DESIGN.md section 9) on LibTorch's
// c10d engine: a TCPStore for the rendezvous (rank 0 hosts it) and the Gloo backend for the
// collectives, as PyTorch's DistributedDataParallel uses them. The training loops stay one
// loop: with world_size 1 every call here is a no-op, so a single process pays nothing.
//
// Every rank draws the whole global batch from (seed, step) and keeps its share (the window
// sampler's rank slots), so N ranks follow the trajectory of one process: gradients are
// summed, the RVQ codebook statistics are summed and gathered in slot order, and rank 0
// decides checkpoints and the time budget for everyone.
//
// Faults: every collective and the rendezvous wait at most `timeout_seconds`; a rank that
// dies or never joins makes the others fail with a Status that says so (never a hang).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "skeleton/status.h"
#include "train/adam.h"

namespace anyrig::train {

struct DistributedOptions {
  int world_size = 1;
  int rank = 0;
  std::string master_addr = "127.0.0.1";  // rank 0's host: it serves the TCPStore
  int master_port = 29500;
  double timeout_seconds = 300;
  bool enabled() const { return world_size > 1; }
};

// WORLD_SIZE, RANK, MASTER_ADDR and MASTER_PORT (the variables torchrun sets) over `base`;
// bad values are an error naming the variable.
Result<DistributedOptions> DistributedFromEnvironment(DistributedOptions base);

// "HOST:PORT" -> master_addr, master_port.
Status ParseMaster(const std::string& text, DistributedOptions* options);

class Communicator {
 public:
  // Joins the group (world_size 1: no connection at all). Errors: a port in use, a rank that
  // never joins within the timeout, ranks that disagree on the world size or on `run_key`
  // (a digest of what must match: config, batch, seed, steps).
  static Result<std::unique_ptr<Communicator>> Connect(const DistributedOptions& options,
                                                       const std::string& run_key);
  ~Communicator();

  int rank() const { return rank_; }
  int world() const { return world_; }
  bool root() const { return rank_ == 0; }

  // Sums the gradients of `params` over the ranks, in place (an undefined gradient counts as
  // zero; one undefined on every rank stays undefined). Flattened into buckets of
  // ~bucket_bytes, all in flight at once.
  Status AllReduceGradients(const std::vector<torch::Tensor>& params,
                            int64_t bucket_bytes = 4 << 20);
  // Sums float tensors over the ranks, in place, as one flat message.
  Status AllReduceSum(const std::vector<torch::Tensor>& tensors);
  // Every rank's `rows` [n_r, ...] (n_r may differ per rank), in rank order.
  Result<std::vector<torch::Tensor>> AllGatherRows(const torch::Tensor& rows);
  // Copies rank 0's values of `tensors` into every rank's, in place.
  Status Broadcast(const std::vector<torch::Tensor>& tensors);
  // The start of a run: rank 0's weights, buffers, Adam moments and step on every rank (so a
  // run resumes from rank 0's checkpoint with any number of ranks).
  Status BroadcastStart(const torch::nn::Module& network, const Adam& adam, int64_t* step);
  // Rank 0's `choice` on every rank (e.g. its clock's RunSchedule::Action).
  Result<int> AgreeOn(int choice);

  double communication_seconds() const { return seconds_; }  // spent in collectives so far

 private:
  struct Group;
  Communicator(int rank, int world, double timeout, std::unique_ptr<Group> group);
  Status Fail(const std::string& what, const std::exception& e) const;
  // `tensors` flattened into one message, all-reduced (sum) or broadcast from rank 0, and
  // copied back in place.
  Status RunFlat(const std::vector<torch::Tensor>& tensors, bool broadcast);

  int rank_ = 0, world_ = 1;
  double timeout_ = 0, seconds_ = 0;
  std::unique_ptr<Group> group_;
};

}  // namespace anyrig::train
