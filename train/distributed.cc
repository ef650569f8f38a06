#include "train/distributed.h"

#include <chrono>
#include <cstdlib>

#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

namespace anyrig::train {
namespace {

using Clock = std::chrono::steady_clock;

// The first line of a c10d exception (the rest is a C++ stack trace).
std::string FirstLine(const std::exception& e) {
  std::string s = e.what();
  const size_t nl = s.find('\n');
  return nl == std::string::npos ? s : s.substr(0, nl);
}

Result<int> ParseInteger(const std::string& text, const std::string& what, int lo, int hi) {
  try {
    size_t used = 0;
    const long v = std::stol(text, &used);
    if (used == text.size() && v >= lo && v <= hi) return static_cast<int>(v);
  } catch (const std::exception&) {
  }
  return Status::Error(what + " needs an integer in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "], got '" + text + "'");
}

std::string StoreText(const std::vector<uint8_t>& v) { return std::string(v.begin(), v.end()); }
std::vector<uint8_t> StoreBytes(const std::string& s) { return {s.begin(), s.end()}; }

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

}  // namespace

struct Communicator::Group {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
};

Status ParseMaster(const std::string& text, DistributedOptions* o) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    return Status::Error("--master needs HOST:PORT, got '" + text + "'");
  }
  auto port = ParseInteger(text.substr(colon + 1), "--master port", 1, 65535);
  if (!port.ok()) return port.status();
  o->master_addr = text.substr(0, colon);
  o->master_port = *port;
  return Status::Ok();
}

Result<DistributedOptions> DistributedFromEnvironment(DistributedOptions o) {
  const char* world = std::getenv("WORLD_SIZE");
  const char* rank = std::getenv("RANK");
  const char* addr = std::getenv("MASTER_ADDR");
  const char* port = std::getenv("MASTER_PORT");
  if (world != nullptr && *world != '\0') {
    auto w = ParseInteger(world, "WORLD_SIZE", 1, 4096);
    if (!w.ok()) return w.status();
    o.world_size = *w;
  }
  if (rank != nullptr && *rank != '\0') {
    auto r = ParseInteger(rank, "RANK", 0, 4095);
    if (!r.ok()) return r.status();
    o.rank = *r;
  }
  if (addr != nullptr && *addr != '\0') o.master_addr = addr;
  if (port != nullptr && *port != '\0') {
    auto p = ParseInteger(port, "MASTER_PORT", 1, 65535);
    if (!p.ok()) return p.status();
    o.master_port = *p;
  }
  return o;
}

Communicator::Communicator(int rank, int world, double timeout, std::unique_ptr<Group> group)
    : rank_(rank), world_(world), timeout_(timeout), group_(std::move(group)) {}

Communicator::~Communicator() = default;

Status Communicator::Fail(const std::string& what, const std::exception& e) const {
  return Status::Error("distributed (rank " + std::to_string(rank_) + " of " +
                       std::to_string(world_) + "): " + what + " failed: " + FirstLine(e) +
                       " (another rank stopped, died or is more than " +
                       std::to_string(static_cast<int>(timeout_)) + " s behind)");
}

Result<std::unique_ptr<Communicator>> Communicator::Connect(const DistributedOptions& o,
                                                            const std::string& run_key) {
  if (o.world_size < 1) return Status::Error("world size must be at least 1");
  if (o.rank < 0 || o.rank >= o.world_size) {
    return Status::Error("rank " + std::to_string(o.rank) + " is outside the world of " +
                         std::to_string(o.world_size) + " (ranks 0.." +
                         std::to_string(o.world_size - 1) + ")");
  }
  if (!o.enabled()) {
    return std::unique_ptr<Communicator>(new Communicator(0, 1, o.timeout_seconds, nullptr));
  }
  if (o.master_port < 1 || o.master_port > 65535) {
    return Status::Error("master port " + std::to_string(o.master_port) + " is not in 1..65535");
  }
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o.timeout_seconds * 1000));
  const std::string where = o.master_addr + ":" + std::to_string(o.master_port);
  const std::string me = "rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size);
  auto group = std::make_unique<Group>();
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(o.master_port);
    so.isServer = o.rank == 0;
    so.numWorkers = static_cast<size_t>(o.world_size);
    so.waitWorkers = false;  // the key exchange below waits, with a message that names who
    so.timeout = timeout;
    group->store = c10::make_intrusive<c10d::TCPStore>(o.master_addr, so);
  } catch (const std::exception& e) {
    if (o.rank == 0) {
      return Status::Error(me + ": cannot serve the rendezvous on " + where + ": " +
                           FirstLine(e) + " (is the port in use?)");
    }
    return Status::Error(me + ": cannot reach rank 0 at " + where + " within " +
                         std::to_string(static_cast<int>(o.timeout_seconds)) + " s: " +
                         FirstLine(e));
  }
  // Who is here and with which run: every rank checks rank 0's view, rank 0 checks everyone's.
  const std::string mine = std::to_string(o.world_size) + " " + run_key;
  try {
    const int64_t claims = group->store->add("anyrig/claims/" + std::to_string(o.rank), 1);
    if (claims > 1) {
      return Status::Error(me + ": another process already joined as rank " +
                           std::to_string(o.rank) + " at " + where);
    }
    group->store->set("anyrig/run/" + std::to_string(o.rank), StoreBytes(mine));
    const std::vector<int> peers = o.rank == 0 ? [&] {
      std::vector<int> all;
      for (int r = 1; r < o.world_size; ++r) all.push_back(r);
      return all;
    }() : std::vector<int>{0};
    for (int r : peers) {
      const std::string key = "anyrig/run/" + std::to_string(r);
      try {
        group->store->wait({key}, timeout);
      } catch (const std::exception&) {
        return Status::Error(me + ": rank " + std::to_string(r) + " did not join at " + where +
                             " within " + std::to_string(static_cast<int>(o.timeout_seconds)) +
                             " s");
      }
      const std::string theirs = StoreText(group->store->get(key));
      if (theirs != mine) {
        const std::string their_world = theirs.substr(0, theirs.find(' '));
        if (their_world != std::to_string(o.world_size)) {
          return Status::Error(me + ": rank " + std::to_string(r) + " runs with world size " +
                               their_world + ", this rank with " +
                               std::to_string(o.world_size));
        }
        return Status::Error(me + ": rank " + std::to_string(r) +
                             " runs another training (config, batch, seed or steps differ)");
      }
    }
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    const char* ifname = std::getenv("GLOO_SOCKET_IFNAME");
    if (ifname != nullptr && *ifname != '\0') {
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    } else if (IsLoopback(o.master_addr)) {
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    options->threads = 2;
    group->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(
        c10::make_intrusive<c10d::PrefixStore>("gloo", group->store), o.rank, o.world_size,
        options);
  } catch (const std::exception& e) {
    return Status::Error(me + ": joining the group at " + where + " failed: " + FirstLine(e));
  }
  return std::unique_ptr<Communicator>(
      new Communicator(o.rank, o.world_size, o.timeout_seconds, std::move(group)));
}

Status Communicator::AllReduceGradients(const std::vector<torch::Tensor>& params,
                                        int64_t bucket_bytes) {
  if (world_ == 1) return Status::Ok();
  const auto start = Clock::now();
  torch::NoGradGuard no_grad;
  struct Bucket {
    std::vector<torch::Tensor> grads;
    torch::Tensor flat;
    c10::intrusive_ptr<c10d::Work> work;
  };
  // Which parameters have a gradient on some rank: the others stay without one, as in a
  // single process (Adam skips them), so N ranks take exactly the steps one would.
  torch::Tensor defined = torch::zeros({static_cast<int64_t>(params.size())});
  for (size_t i = 0; i < params.size(); ++i) defined[i] = params[i].grad().defined() ? 1.0 : 0.0;
  try {
    std::vector<torch::Tensor> one = {defined};
    group_->gloo->allreduce(one)->wait(std::chrono::milliseconds(static_cast<int64_t>(timeout_ * 1000)));
  } catch (const std::exception& e) {
    return Fail("gradient all-reduce", e);
  }
  std::vector<Bucket> buckets(1);
  int64_t bytes = 0;
  for (size_t i = 0; i < params.size(); ++i) {
    if (defined[i].item<double>() == 0) continue;
    torch::Tensor p = params[i];
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    if (bytes > 0 && bytes + p.numel() * 4 > bucket_bytes) {
      buckets.emplace_back();
      bytes = 0;
    }
    buckets.back().grads.push_back(p.grad());
    bytes += p.numel() * 4;
  }
  if (buckets.back().grads.empty()) buckets.pop_back();
  try {
    // Launched one after another, so a bucket travels while the next one is flattened.
    for (Bucket& b : buckets) {
      std::vector<torch::Tensor> views;
      for (const torch::Tensor& g : b.grads) views.push_back(g.reshape(-1));
      b.flat = torch::cat(views);
      std::vector<torch::Tensor> one = {b.flat};
      b.work = group_->gloo->allreduce(one);
    }
    for (Bucket& b : buckets) {
      b.work->wait(std::chrono::milliseconds(static_cast<int64_t>(timeout_ * 1000)));
      int64_t at = 0;
      for (torch::Tensor& g : b.grads) {
        g.copy_(b.flat.narrow(0, at, g.numel()).view_as(g));
        at += g.numel();
      }
    }
  } catch (const std::exception& e) {
    return Fail("gradient all-reduce", e);
  }
  seconds_ += std::chrono::duration<double>(Clock::now() - start).count();
  return Status::Ok();
}

Status Communicator::RunFlat(const std::vector<torch::Tensor>& tensors, bool broadcast) {
  if (world_ == 1) return Status::Ok();
  const auto start = Clock::now();
  torch::NoGradGuard no_grad;
  // Gloo moves numbers, not bools: a broadcast travels as float64 (exact for float32, int64
  // step counts below 2^53 and bools), a sum as float32.
  const torch::ScalarType type = broadcast ? torch::kDouble : torch::kFloat;
  std::vector<torch::Tensor> views;
  for (const torch::Tensor& t : tensors) views.push_back(t.to(type).reshape(-1));
  std::vector<torch::Tensor> one = {torch::cat(views)};
  try {
    auto work = broadcast ? group_->gloo->broadcast(one) : group_->gloo->allreduce(one);
    work->wait(std::chrono::milliseconds(static_cast<int64_t>(timeout_ * 1000)));
  } catch (const std::exception& e) {
    return Fail(broadcast ? "broadcast" : "all-reduce", e);
  }
  int64_t at = 0;
  for (const torch::Tensor& t : tensors) {
    torch::Tensor out = t;
    out.copy_(one[0].narrow(0, at, t.numel()).view_as(t));
    at += t.numel();
  }
  seconds_ += std::chrono::duration<double>(Clock::now() - start).count();
  return Status::Ok();
}

Status Communicator::AllReduceSum(const std::vector<torch::Tensor>& tensors) {
  return RunFlat(tensors, false);
}

Status Communicator::Broadcast(const std::vector<torch::Tensor>& tensors) {
  return RunFlat(tensors, true);
}

Status Communicator::BroadcastStart(const torch::nn::Module& network, const Adam& adam,
                                    int64_t* step) {
  if (world_ == 1) return Status::Ok();
  std::vector<torch::Tensor> all;
  for (const auto& p : network.named_parameters(true)) all.push_back(p.value());
  for (const auto& b : network.named_buffers(true)) all.push_back(b.value());
  for (const torch::Tensor& m : adam.moments()) all.push_back(m);
  torch::Tensor step_tensor = torch::full({1}, static_cast<double>(*step), torch::kDouble);
  all.push_back(step_tensor);
  Status s = Broadcast(all);
  if (s.ok()) *step = static_cast<int64_t>(step_tensor.item<double>());
  return s;
}

Result<int> Communicator::AgreeOn(int choice) {
  torch::Tensor t = torch::full({1}, static_cast<double>(choice), torch::kDouble);
  Status s = Broadcast({t});
  if (!s.ok()) return s;
  return static_cast<int>(t.item<double>());
}

Result<std::vector<torch::Tensor>> Communicator::AllGatherRows(const torch::Tensor& rows) {
  if (world_ == 1) return std::vector<torch::Tensor>{rows};
  const auto start = Clock::now();
  torch::NoGradGuard no_grad;
  const auto wait_ms = std::chrono::milliseconds(static_cast<int64_t>(timeout_ * 1000));
  std::vector<torch::Tensor> counts_in = {torch::full({1}, rows.size(0), torch::kLong)};
  std::vector<std::vector<torch::Tensor>> counts_out(1);
  for (int r = 0; r < world_; ++r) counts_out[0].push_back(torch::zeros({1}, torch::kLong));
  try {
    group_->gloo->allgather(counts_out, counts_in)->wait(wait_ms);
  } catch (const std::exception& e) {
    return Fail("row count all-gather", e);
  }
  int64_t most = 0;
  for (const torch::Tensor& c : counts_out[0]) most = std::max(most, c.item<int64_t>());
  std::vector<int64_t> shape = rows.sizes().vec();
  shape[0] = most;
  torch::Tensor padded = torch::zeros(shape, rows.options());
  padded.narrow(0, 0, rows.size(0)).copy_(rows);
  std::vector<torch::Tensor> in = {padded};
  std::vector<std::vector<torch::Tensor>> out(1);
  for (int r = 0; r < world_; ++r) out[0].push_back(torch::zeros(shape, rows.options()));
  try {
    group_->gloo->allgather(out, in)->wait(wait_ms);
  } catch (const std::exception& e) {
    return Fail("all-gather", e);
  }
  std::vector<torch::Tensor> result;
  for (int r = 0; r < world_; ++r) {
    result.push_back(out[0][r].narrow(0, 0, counts_out[0][r].item<int64_t>()));
  }
  seconds_ += std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace anyrig::train
