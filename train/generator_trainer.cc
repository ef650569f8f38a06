#include "train/generator_trainer.h"

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "generator/model.h"
#include "generator/sampling.h"
#include "pipeline/motion_codec.h"
#include "pipeline/tokens_file.h"
#include "skeleton/features.h"
#include "skeleton/manifest.h"
#include "skeleton/mirror.h"
#include "text/sentence_encoder.h"
#include "tokenizer/hdf5_io.h"
#include "train/adam.h"
#include "train/run_schedule.h"
#include "train/distributed.h"
#include "train/fine_tune.h"
#include "train/sampler.h"
#include "train/weight_average.h"

namespace anyrig::train {
namespace {

using Clock = std::chrono::steady_clock;
namespace F = torch::nn::functional;

std::string Fmt(double v, int p = 4) {
  std::ostringstream o;
  o << std::setprecision(p) << v;
  return o.str();
}

// One training (or validation) batch, padded to its longest sequence.
struct Batch {
  torch::Tensor ids, masked_target;      // [B, S]: corrupted layer 0, targets (-100: no loss)
  torch::Tensor tokens, residual_target; // [B, S, Q], [B, S] layer q (-100 at padding)
  torch::Tensor q, pad, text, dropped;   // [B], [B, S] bool, [B, 512], [B] bool
  torch::Tensor length_target;           // [B] class = tokens - 1
  std::vector<int> rigs;                 // [B]
};

class BatchSampler {
 public:
  BatchSampler(const TokenCorpus& corpus, const std::vector<int>& items,
               const generator::GeneratorConfig& cfg, int layers, int codebook_size)
      : corpus_(corpus), items_(items), cfg_(cfg), layers_(layers), codes_(codebook_size) {
    for (int i : items) {
      const TokenSequence& s = corpus.sequences[i];
      if (s.family == "human") {
        humans_.push_back(i);
      } else {
        species_[s.species].push_back(i);
      }
    }
    for (auto& kv : species_) species_names_.push_back(kv.first);
  }

  Batch Sample(uint64_t seed, int64_t step, int batch, bool train) const {
    std::mt19937_64 rng(StepSeed(seed, step, 11));
    std::uniform_real_distribution<double> u(0, 1);
    const int crop = cfg_.train.crop_tokens;
    struct Item {
      int seq, caption, start, len, q;
      bool dropped;
      double r;
    };
    std::vector<Item> picked;
    for (int b = 0; b < batch; ++b) {
      int seq;
      const bool creature = !species_names_.empty() &&
                            (humans_.empty() || u(rng) < cfg_.train.creature_share);
      if (creature) {
        const auto& clips = species_.at(species_names_[rng() % species_names_.size()]);
        seq = clips[rng() % clips.size()];
      } else {
        seq = humans_[rng() % humans_.size()];
      }
      const TokenSequence& s = corpus_.sequences[seq];
      Item it;
      it.seq = seq;
      it.caption = s.captions.empty() ? -1 : s.captions[rng() % s.captions.size()];
      const int n = static_cast<int>(s.tokens.size(0));
      it.len = std::min(n, crop);
      it.start = n > crop ? static_cast<int>(rng() % (n - crop + 1)) : 0;
      it.q = 1 + static_cast<int>(rng() % (layers_ - 1));
      it.dropped = it.caption < 0 || (train && u(rng) < cfg_.train.cond_drop);
      it.r = u(rng);
      picked.push_back(it);
    }
    int S = 0;
    for (const Item& it : picked) S = std::max(S, it.len);
    const int B = batch, Q = layers_, K = codes_;
    Batch out;
    out.ids = torch::full({B, S}, K + 1, torch::kLong);
    out.masked_target = torch::full({B, S}, -100, torch::kLong);
    out.tokens = torch::zeros({B, S, Q}, torch::kLong);
    out.residual_target = torch::full({B, S}, -100, torch::kLong);
    out.q = torch::zeros({B}, torch::kLong);
    out.pad = torch::ones({B, S}, torch::kBool);
    out.text = torch::zeros({B, corpus_.text.size(1)});
    out.dropped = torch::zeros({B}, torch::kBool);
    out.length_target = torch::zeros({B}, torch::kLong);
    auto ids = out.ids.accessor<int64_t, 2>();
    auto mt = out.masked_target.accessor<int64_t, 2>();
    auto rt = out.residual_target.accessor<int64_t, 2>();
    auto toks = out.tokens.accessor<int64_t, 3>();
    auto pad = out.pad.accessor<bool, 2>();
    for (int b = 0; b < B; ++b) {
      const Item& it = picked[b];
      const TokenSequence& s = corpus_.sequences[it.seq];
      const auto src = s.tokens.accessor<int64_t, 2>();
      const int m = generator::MaskedCount(it.len, it.r);
      std::vector<int> order(it.len);
      for (int k = 0; k < it.len; ++k) order[k] = k;
      std::shuffle(order.begin(), order.end(), rng);
      std::vector<bool> mask(it.len, false);
      for (int k = 0; k < m; ++k) mask[order[k]] = true;
      for (int t = 0; t < it.len; ++t) {
        const int64_t id = src[it.start + t][0];
        pad[b][t] = false;
        for (int l = 0; l < Q; ++l) toks[b][t][l] = src[it.start + t][l];
        rt[b][t] = src[it.start + t][it.q];
        ids[b][t] = id;
        if (mask[t]) {
          mt[b][t] = id;
          const double c = u(rng);  // BERT: 80% mask, 10% a random code, 10% unchanged
          if (c < 0.8) {
            ids[b][t] = K;
          } else if (c < 0.9) {
            ids[b][t] = static_cast<int64_t>(rng() % K);
          }
        }
      }
      out.q[b] = it.q;
      out.dropped[b] = it.dropped;
      if (it.caption >= 0) out.text[b] = corpus_.text[it.caption];
      const int full = static_cast<int>(s.tokens.size(0));
      out.length_target[b] = std::min(full, cfg_.model.max_tokens) - 1;
      out.rigs.push_back(s.rig);
    }
    return out;
  }

 private:
  const TokenCorpus& corpus_;
  std::vector<int> items_;
  const generator::GeneratorConfig& cfg_;
  int layers_, codes_;
  std::vector<int> humans_;
  std::map<std::string, std::vector<int>> species_;
  std::vector<std::string> species_names_;
};

// Rows rank, rank + world, ... of a batch every rank drew whole: a data-parallel rank's share.
Batch Shard(const Batch& b, int rank, int world) {
  if (world == 1) return b;
  const int64_t B = b.ids.size(0);
  const torch::Tensor rows = torch::arange(rank, B, world, torch::kLong);
  Batch out;
  out.ids = b.ids.index_select(0, rows);
  out.masked_target = b.masked_target.index_select(0, rows);
  out.tokens = b.tokens.index_select(0, rows);
  out.residual_target = b.residual_target.index_select(0, rows);
  out.q = b.q.index_select(0, rows);
  out.pad = b.pad.index_select(0, rows);
  out.text = b.text.index_select(0, rows);
  out.dropped = b.dropped.index_select(0, rows);
  out.length_target = b.length_target.index_select(0, rows);
  for (int64_t i = rank; i < B; i += world) out.rigs.push_back(b.rigs[i]);
  return out;
}

// What the losses are averaged over: counted on the whole batch, so the ranks' shares of a
// sum add up to the mean one process would take.
struct LossCounts {
  double masked = 1, residual = 1, samples = 1;
  explicit LossCounts(const Batch& whole)
      : masked(std::max<int64_t>(1, (whole.masked_target != -100).sum().item<int64_t>())),
        residual(std::max<int64_t>(1, (whole.residual_target != -100).sum().item<int64_t>())),
        samples(static_cast<double>(whole.ids.size(0))) {}
};

struct StepResult {
  torch::Tensor loss;
  // sums over this rank's rows (cross-entropies, correct predictions), to be summed over ranks
  double masked_ce = 0, masked_hits = 0, residual_ce = 0, residual_hits = 0, length_ce = 0;
};

StepResult Forward(generator::GeneratorNetwork& net, const TokenCorpus& corpus, const Batch& b,
                   double length_weight, const LossCounts& counts) {
  // rig tokens once per rig of the batch
  std::map<int, torch::Tensor> rig_tok;
  std::vector<torch::Tensor> rows;
  for (int r : b.rigs) {
    auto it = rig_tok.find(r);
    if (it == rig_tok.end()) it = rig_tok.emplace(r, net->RigToken(corpus.rigs[r])).first;
    rows.push_back(it->second);
  }
  const torch::Tensor rig = torch::stack(rows);
  const torch::Tensor text = net->TextToken(b.text, b.dropped);
  const torch::Tensor ml = net->MaskedLogits(b.ids, text, rig, b.pad);
  const torch::Tensor rl = net->ResidualLogits(b.tokens, b.q, text, rig, b.pad);
  const torch::Tensor ll = net->LengthLogits(text, rig);
  const int64_t K = ml.size(2);
  const auto sum = F::CrossEntropyFuncOptions().ignore_index(-100).reduction(torch::kSum);
  StepResult r;
  const torch::Tensor mce = F::cross_entropy(ml.reshape({-1, K}), b.masked_target.reshape(-1), sum);
  const torch::Tensor rce = F::cross_entropy(rl.reshape({-1, K}), b.residual_target.reshape(-1), sum);
  const torch::Tensor lce = F::cross_entropy(ll, b.length_target, sum);
  r.loss = mce / counts.masked + rce / counts.residual + length_weight * lce / counts.samples;
  torch::NoGradGuard no_grad;
  auto hits = [](const torch::Tensor& logits, const torch::Tensor& target) {
    return ((logits.argmax(-1) == target) & (target != -100)).sum().item<double>();
  };
  r.masked_ce = mce.item<double>();
  r.residual_ce = rce.item<double>();
  r.length_ce = lce.item<double>();
  r.masked_hits = hits(ml, b.masked_target);
  r.residual_hits = hits(rl, b.residual_target);
  return r;
}

// Means of a step's sums (after they were summed over the ranks).
struct StepMeans {
  double masked_ce, masked_acc, residual_ce, residual_acc, length_ce;
  StepMeans(const StepResult& r, const LossCounts& c)
      : masked_ce(r.masked_ce / c.masked), masked_acc(r.masked_hits / c.masked),
        residual_ce(r.residual_ce / c.residual), residual_acc(r.residual_hits / c.residual),
        length_ce(r.length_ce / c.samples) {}
};

}  // namespace

bool IsLoop(const torch::Tensor& features, double tolerance) {
  if (features.size(0) < 4) return false;
  const torch::Tensor first = features[0].narrow(1, kFeatureQ, 6);
  const torch::Tensor last = features[features.size(0) - 1].narrow(1, kFeatureQ, 6);
  return (first - last).abs().mean().item<double>() < tolerance;
}

torch::Tensor RepeatLoop(const torch::Tensor& features, int frames) {
  std::vector<torch::Tensor> parts = {features};
  int64_t n = features.size(0);
  const torch::Tensor cycle = features.narrow(0, 1, features.size(0) - 1);
  while (n < frames) {
    parts.push_back(cycle);
    n += cycle.size(0);
  }
  return torch::cat(parts);
}

Result<TokenCorpus> BuildTokenCorpus(const pipeline::MotionCodec& codec, const Corpus& corpus,
                                     text::SentenceEncoder* encoder,
                                     const TokenCorpusOptions& options) {
  const tokenizer::TokenizerConfig& tc = codec.model().config();
  TokenCorpus out;
  for (const CorpusRig& rig : corpus.rigs) {
    auto t = pipeline::MakeRigTensors(rig, codec.model().stats(), tc.model.text_dim);
    if (!t.ok()) return t.status();
    out.rigs.push_back(std::move(t).value());
    out.rig_names.push_back(rig.name);
  }
  const int loop_frames = static_cast<int>(std::ceil(options.loop_seconds * tc.data.fps));
  std::vector<bool> looped(corpus.clips.size(), false);
  for (size_t i = 0; i < corpus.clips.size(); ++i) {
    const CorpusClip& c = corpus.clips[i];
    looped[i] = c.family != "human" && c.frames() < loop_frames && IsLoop(c.features);
  }
  // The clips to tokenize: every corpus clip, then the mirrored training clips.
  std::vector<std::vector<int>> partners(corpus.rigs.size());
  if (options.mirror) {
    for (size_t r = 0; r < corpus.rigs.size(); ++r) {
      auto p = MirrorPartners(corpus.rigs[r].skeleton);
      if (p.ok()) partners[r] = std::move(p).value();
    }
  }
  struct Item {
    int clip;
    bool mirrored;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < corpus.clips.size(); ++i) items.push_back({static_cast<int>(i), false});
  for (size_t i = 0; i < corpus.clips.size(); ++i) {
    const CorpusClip& c = corpus.clips[i];
    if (c.split == "train" && !partners[c.rig].empty()) items.push_back({static_cast<int>(i), true});
  }
  const auto source_of = [&](const Item& item) {
    return corpus.clips[item.clip].file + (item.mirrored ? " (mirrored)" : "");
  };
  // Cached tokens: the same tokenizer, the same clips in the same order.
  std::vector<torch::Tensor> tokens(items.size());
  bool cached = false;
  struct stat st;
  if (!options.cache.empty() && stat(options.cache.c_str(), &st) == 0) {
    auto file = pipeline::ReadTokensFile(options.cache);
    if (file.ok() && file->model_hash == codec.model_hash() && file->clips.size() == items.size()) {
      cached = true;
      for (size_t i = 0; i < items.size() && cached; ++i) {
        cached = file->clips[i].source == source_of(items[i]);
        tokens[i] = file->clips[i].tokens.to(torch::kLong);
      }
    }
  }
  if (!cached) {
    pipeline::TokensFile file;
    file.model_hash = codec.model_hash();
    file.layers = tc.bottleneck.layers;
    file.codebook_size = tc.bottleneck.codebook_size;
    file.downsample = tc.bottleneck.downsample;
    file.model_fps = tc.data.fps;
    for (size_t i = 0; i < items.size(); ++i) {
      const CorpusClip& c = corpus.clips[items[i].clip];
      if (options.verbose && (i % 50 == 0 || i + 1 == items.size())) {
        std::cerr << "\rtokenizing the corpus: " << i + 1 << "/" << items.size() << std::flush;
      }
      torch::Tensor f = looped[items[i].clip] ? RepeatLoop(c.features, loop_frames) : c.features;
      if (items[i].mirrored) {
        auto m = MirroredFeatures(corpus.rigs[c.rig], partners[c.rig], f, tc.data.fps, options.features);
        if (!m.ok()) return m.status().WithPrefix(c.file);
        f = std::move(m).value();
      }
      auto t = codec.TokenizeFeatures(f, out.rigs[c.rig]);
      if (!t.ok()) return t.status().WithPrefix(c.file);
      tokens[i] = t->to(torch::kLong);
      pipeline::TokenClip tc_clip;
      tc_clip.source = source_of(items[i]);
      tc_clip.name = pipeline::TokenGroupName(tc_clip.source);
      tc_clip.fps = c.source_fps;
      tc_clip.frames = c.frames();
      tc_clip.model_frames = f.size(0);
      tc_clip.rig_hash = corpus.rigs[c.rig].key;
      for (const std::string& text : c.captions) {
        tc_clip.captions.push_back(items[i].mirrored ? MirrorCaption(text) : text);
      }
      tc_clip.tokens = *t;
      file.clips.push_back(std::move(tc_clip));
    }
    if (options.verbose) std::cerr << "\n";
    if (!options.cache.empty()) {
      Status s = pipeline::WriteTokensFile(options.cache, file);
      if (!s.ok()) std::cerr << "token corpus: cache not written: " << s.message() << "\n";
    }
  }
  std::map<std::string, int> caption_row;
  const auto caption_rows = [&](const std::vector<std::string>& texts, bool mirrored) {
    std::vector<int> rows;
    for (const std::string& original : texts) {
      const std::string text = mirrored ? MirrorCaption(original) : original;
      auto [it, added] = caption_row.emplace(text, static_cast<int>(out.captions.size()));
      if (added) out.captions.push_back(text);
      rows.push_back(it->second);
    }
    return rows;
  };
  const double tokens_per_second = tc.data.fps / tc.bottleneck.downsample;
  for (size_t i = 0; i < items.size(); ++i) {
    const CorpusClip& c = corpus.clips[items[i].clip];
    TokenSequence s;
    s.file = source_of(items[i]);
    s.species = c.species;
    s.family = c.family;
    s.split = c.split;
    s.rig = c.rig;
    s.tokens = tokens[i];
    s.looped = looped[items[i].clip];
    s.mirrored = items[i].mirrored;
    s.captions = caption_rows(c.captions, items[i].mirrored);
    // Each caption segment: a sequence of its own, cut from the clip's tokens.
    const auto segments = options.segments.find(c.file);
    out.sequences.push_back(std::move(s));
    if (segments == options.segments.end()) continue;
    const int64_t length = tokens[i].size(0);
    for (const CaptionSegment& g : segments->second) {
      const int64_t a = std::max<int64_t>(0, static_cast<int64_t>(std::floor(g.start_s * tokens_per_second)));
      const int64_t b = std::min<int64_t>(length, static_cast<int64_t>(std::ceil(g.end_s * tokens_per_second)));
      if (b - a < 2 || g.captions.empty()) continue;
      TokenSequence part = out.sequences.back();
      std::ostringstream name;
      name << source_of(items[i]) << " [" << g.start_s << " s, " << g.end_s << " s]";
      part.file = name.str();
      part.tokens = tokens[i].narrow(0, a, b - a);
      part.looped = false;
      part.segment = true;
      part.captions = caption_rows(g.captions, items[i].mirrored);
      out.sequences.push_back(std::move(part));
    }
  }
  if (out.captions.empty()) {
    out.text = torch::zeros({0, 512});
  } else {
    auto e = encoder->Embed(out.captions);
    if (!e.ok()) return e.status().WithPrefix("captions");
    out.text = torch::tensor(*e).view({static_cast<int64_t>(out.captions.size()), -1});
  }
  return out;
}

std::map<std::string, std::vector<CaptionSegment>> ManifestSegments(const std::string& manifest) {
  std::map<std::string, std::vector<CaptionSegment>> out;
  if (manifest.empty()) return out;
  auto entries = ReadManifest(manifest);
  if (!entries.ok()) return out;
  for (const ManifestEntry& e : *entries) {
    if (!e.segments.empty()) out[e.file] = e.segments;
  }
  return out;
}

Status TrainGenerator(const TrainGeneratorOptions& o, std::ostream& log) {
  text::SetTorchThreads(o.threads);
  // The config: the file given, or (fine-tuning without one) the --init-from model's own.
  std::unique_ptr<generator::GeneratorModel> source;
  if (!o.init_from.empty()) {
    auto loaded = generator::LoadGeneratorModel(o.init_from);
    if (!loaded.ok()) return loaded.status();
    source = std::move(loaded).value();
  }
  Result<generator::GeneratorConfig> config = Status::Error("no config");
  if (!o.config.empty()) {
    config = generator::LoadGeneratorConfig(o.config);
  } else if (source) {
    config = source->config();
  }
  if (!config.ok()) return config.status();
  if (o.batch > 0) config->train.batch = o.batch;
  if (o.steps >= 0) config->train.steps = static_cast<int>(o.steps);
  if (o.lr > 0) config->train.lr = o.lr;
  if (o.warmup_steps >= 0) config->train.warmup_steps = o.warmup_steps;
  Status valid = config->Validate();
  if (!valid.ok()) return valid.WithPrefix("options");
  if (config->train.batch < o.distributed.world_size) {
    return Status::Error("a world of " + std::to_string(o.distributed.world_size) +
                         " ranks needs a batch of at least as many samples");
  }
  const bool root = o.distributed.rank == 0;
  mkdir(o.out_dir.c_str(), 0755);
  struct stat st;
  if (stat(o.out_dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return Status::Error(o.out_dir + ": cannot create the output folder");
  }
  const std::string checkpoint_path = o.out_dir + "/checkpoint.h5";
  const std::string model_path = o.out_dir + "/model.h5";
  auto encoder = text::SentenceEncoder::Load(text::DefaultWeightsPath());
  if (!encoder.ok()) return encoder.status().WithPrefix("sentence encoder");
  const std::string tokenizer_path =
      o.tokenizer.empty() ? pipeline::DefaultTokenizerPath() : o.tokenizer;
  auto codec = pipeline::MotionCodec::Load(tokenizer_path, encoder->get(), o.corpus.profiles_dir);
  if (!codec.ok()) return codec.status();
  const tokenizer::TokenizerConfig& tc = (*codec)->model().config();
  if (tc.bottleneck.kind != "rvq") return Status::Error(tokenizer_path + ": not an RVQ tokenizer");

  CorpusOptions corpus_options = o.corpus;
  if (corpus_options.cache.empty()) corpus_options.cache = o.out_dir + "/corpus.h5";
  corpus_options.verbose = !o.quiet;
  std::string validation_split = o.validation_split;
  if (!corpus_options.manifest.empty()) {
    corpus_options.splits = {"train"};
    if (!validation_split.empty()) corpus_options.splits.push_back(validation_split);
  }
  auto corpus = LoadCorpus(corpus_options, tc.data, encoder->get());
  if (!corpus.ok()) return corpus.status();
  if (o.holdout_every > 0 && HoldOutClips(&*corpus, o.holdout_every) > 0) {
    validation_split = "heldout";
  }
  std::ostringstream cache_name;
  cache_name << o.out_dir << "/tokens_loop" << config->train.loop_seconds << ".h5";
  TokenCorpusOptions token_options;
  token_options.loop_seconds = config->train.loop_seconds;
  token_options.mirror = config->train.mirror;
  if (config->train.segments) token_options.segments = ManifestSegments(corpus_options.manifest);
  token_options.features.contact_height = tc.data.contact_height;
  token_options.features.contact_speed = tc.data.contact_speed;
  token_options.cache = cache_name.str();
  token_options.verbose = !o.quiet;
  auto tokens = BuildTokenCorpus(**codec, *corpus, encoder->get(), token_options);
  if (!tokens.ok()) return tokens.status();
  std::vector<int> train_items, val_items;
  int looped = 0;
  for (size_t i = 0; i < tokens->sequences.size(); ++i) {
    const TokenSequence& s = tokens->sequences[i];
    looped += s.looped;
    if (s.captions.empty()) continue;
    if (s.split == "train") train_items.push_back(static_cast<int>(i));
    if (s.split == validation_split) val_items.push_back(static_cast<int>(i));
  }
  if (train_items.empty()) {
    return Status::Error("no training clip with a caption (a folder needs captions.jsonl or a "
                         ".txt beside each clip)");
  }

  generator::TokenVocabulary vocabulary;
  vocabulary.layers = tc.bottleneck.layers;
  vocabulary.codebook_size = tc.bottleneck.codebook_size;
  vocabulary.downsample = tc.bottleneck.downsample;
  vocabulary.fps = tc.data.fps;
  vocabulary.tokenizer_hash = (*codec)->model_hash();
  std::unique_ptr<generator::GeneratorModel> model;
  tokenizer::TrainingState state;
  bool resumed = false;
  if (o.resume && stat(checkpoint_path.c_str(), &st) == 0) {
    auto loaded = generator::LoadGeneratorModel(checkpoint_path, &state);
    if (!loaded.ok()) return loaded.status();
    model = std::move(loaded).value();
    resumed = true;
  } else if (source) {
    generator::GeneratorConfig merged = source->config();
    merged.train = config->train;
    model = std::make_unique<generator::GeneratorModel>(merged, vocabulary, o.seed);
    torch::NoGradGuard no_grad;
    auto src = source->network->named_parameters(true);
    for (auto& p : model->network->named_parameters(true)) {
      if (!o.reinitialize) p.value().copy_(src[p.key()]);
    }
    if (source->vocabulary().tokenizer_hash != vocabulary.tokenizer_hash && !o.new_tokenizer) {
      return Status::Error(o.init_from + " was trained on the tokens of another tokenizer than " +
                           tokenizer_path + " (--new-tokenizer continues it on the new tokens)");
    }
    if (source->vocabulary().layers != vocabulary.layers ||
        source->vocabulary().codebook_size != vocabulary.codebook_size) {
      return Status::Error(o.init_from + " learnt " + std::to_string(source->vocabulary().layers) +
                           " layers of " + std::to_string(source->vocabulary().codebook_size) +
                           " codes; " + tokenizer_path + " gives " +
                           std::to_string(vocabulary.layers) + " of " +
                           std::to_string(vocabulary.codebook_size));
    }
  } else {
    model = std::make_unique<generator::GeneratorModel>(*config, vocabulary, o.seed);
  }
  source.reset();
  if (model->vocabulary().tokenizer_hash != vocabulary.tokenizer_hash ||
      model->vocabulary().layers != vocabulary.layers ||
      model->vocabulary().codebook_size != vocabulary.codebook_size) {
    return Status::Error("the generator being continued was trained on the tokens of another "
                         "tokenizer than " + tokenizer_path);
  }
  const generator::GeneratorConfig& cfg = model->config();
  BatchSampler sampler(*tokens, train_items, cfg, vocabulary.layers, vocabulary.codebook_size);
  BatchSampler validation(*tokens, val_items, cfg, vocabulary.layers, vocabulary.codebook_size);
  auto trainable = TrainableParameters(model->network->named_parameters(), o.freeze, true);
  if (!trainable.ok()) return trainable.status();
  Adam adam(*trainable, cfg.train.adam_beta1, cfg.train.adam_beta2);
  if (resumed) {
    Status s = adam.Load(state);
    if (!s.ok()) return s.WithPrefix(checkpoint_path);
  }
  int64_t step = resumed ? state.step : 0;
  const int64_t last = o.steps >= 0 ? o.steps : cfg.train.steps;

  std::string key_text = generator::GeneratorConfigToYaml(cfg) + " seed " +
                         std::to_string(o.seed) + " last " + std::to_string(last) + " tokenizer " +
                         vocabulary.tokenizer_hash;
  for (const std::string& f : o.freeze) key_text += " freeze " + f;
  auto comm = Communicator::Connect(o.distributed,
                                    tokenizer::HexDigest(key_text.data(), key_text.size()));
  if (!comm.ok()) return comm.status();
  Status started = (*comm)->BroadcastStart(*model->network, adam, &step);
  if (!started.ok()) return started;
  const int rank = (*comm)->rank(), world = (*comm)->world();
  // Every rank has the same weights after each step, so rank 0 alone keeps their average.
  WeightAverage average(model->network->named_parameters(), root ? cfg.train.weight_average : 0);
  // Early stop (train.patience): the best validated masked cross-entropy, its step, and the
  // validations since; the best weights go to best.h5.
  const std::string best_path = o.out_dir + "/best.h5";
  double best_masked = std::numeric_limits<double>::infinity();
  int64_t best_step = -1;
  int since_best = 0;
  if (resumed) {
    Status s = average.Load(state);
    if (!s.ok()) return s.WithPrefix(checkpoint_path);
    const auto kept = state.tensors.find("early_stop");
    if (kept != state.tensors.end() && kept->second.numel() == 3) {
      const torch::Tensor k = kept->second.to(torch::kDouble);
      best_masked = k[0].item<double>();
      best_step = static_cast<int64_t>(k[1].item<double>());
      since_best = static_cast<int>(k[2].item<double>());
    }
  }
  int mirrored = 0, segments = 0;
  for (int i : train_items) {
    mirrored += tokens->sequences[i].mirrored;
    segments += tokens->sequences[i].segment;
  }
  for (const std::string& why : corpus->skipped) log << "skipped " << why << "\n";
  log << "train generator: config " << cfg.name << ", " << model->ParameterCount()
      << " parameters, tokenizer " << tokenizer_path << " (" << vocabulary.tokenizer_hash << "), "
      << train_items.size() << " training sequences (" << looped << " creature loops repeated to "
      << cfg.train.loop_seconds << " s, " << mirrored << " mirrored, " << segments
      << " caption segments), " << val_items.size() << " validation clips, "
      << tokens->captions.size() << " captions, batch " << cfg.train.batch << ", steps " << step
      << " -> " << last << ", seed " << o.seed << ", threads " << o.threads
      << (resumed ? ", resumed" : "");
  if (!o.freeze.empty()) {
    log << ", frozen:";
    for (const std::string& f : o.freeze) log << " " << f;
  }
  if (world > 1) log << ", rank " << rank << " of " << world;
  log << "\n" << std::flush;

  auto save = [&](bool final_model) -> Status {
    if (!root) return Status::Ok();
    tokenizer::TrainingState s;
    s.step = step;
    adam.Save(&s);
    average.Save(&s);
    s.tensors["early_stop"] = torch::tensor(
        {best_masked, static_cast<double>(best_step), static_cast<double>(since_best)},
        torch::kDouble);
    Status ok = generator::SaveGeneratorModel(checkpoint_path, *model, &s);
    if (ok.ok() && final_model) {
      if (cfg.train.patience > 0 && best_step >= 0) {
        // the best validated weights are the run's model
        auto best = generator::LoadGeneratorModel(best_path);
        if (!best.ok()) return best.status();
        ok = generator::SaveGeneratorModel(model_path, **best, nullptr, o.half_model,
                                           {{"trained_steps", std::to_string(best_step)}});
      } else {
        WeightAverage::Swapped averaged = average.SwapIn();
        std::map<std::string, std::string> attributes = {{"trained_steps", std::to_string(step)}};
        if (average.enabled()) attributes["weight_average"] = Fmt(cfg.train.weight_average, 6);
        ok = generator::SaveGeneratorModel(model_path, *model, nullptr, o.half_model, attributes);
      }
    }
    return ok;
  };
  // Validation: masked / residual / length cross-entropy on fixed held-out batches.
  auto validate = [&](double* masked_ce = nullptr) {
    torch::NoGradGuard no_grad;
    model->network->eval();
    WeightAverage::Swapped averaged = average.SwapIn();  // validate what the run ships
    double v[5] = {0, 0, 0, 0, 0};
    const int rounds = 4;
    for (int k = 0; k < rounds; ++k) {
      const Batch vb = validation.Sample(o.seed, -1 - k, 64, false);
      const LossCounts counts(vb);
      const StepMeans m(Forward(model->network, *tokens, vb, cfg.train.length_weight, counts),
                        counts);
      v[0] += m.masked_ce / rounds;
      v[1] += m.masked_acc / rounds;
      v[2] += m.residual_ce / rounds;
      v[3] += m.residual_acc / rounds;
      v[4] += m.length_ce / rounds;
    }
    model->network->train();
    if (masked_ce != nullptr) *masked_ce = v[0];
    std::ostringstream line;
    line << "masked " << Fmt(v[0]) << " acc " << Fmt(v[1], 3) << " residual " << Fmt(v[2])
         << " acc " << Fmt(v[3], 3) << " length " << Fmt(v[4]) << " (" << rounds * 64 << " "
         << validation_split << " samples)";
    return line.str();
  };
  const bool fine_tune_summary = root && !o.init_from.empty() && !val_items.empty() && !resumed;
  const std::string before = fine_tune_summary ? validate() : "";

  RunSchedule schedule(cfg.train.checkpoint_minutes, o.max_minutes);
  auto window_clock = Clock::now();
  double samples_since = 0, loss_acc = 0, mce = 0, macc = 0, rce = 0, racc = 0, lce = 0;
  double comm_since = 0;
  int acc_n = 0;
  model->network->train();
  while (step < last) {
    const double lr = WarmupDecayRate(cfg.train.lr, cfg.train.warmup_steps,
                                      cfg.train.decay_per_1000, cfg.train.min_lr_ratio, step);
    const Batch whole = sampler.Sample(o.seed, step, cfg.train.batch, true);
    const LossCounts counts(whole);
    const Batch batch = Shard(whole, rank, world);
    torch::manual_seed(StepSeed(o.seed, step, 12 + 1000 * rank));  // dropout
    adam.ZeroGrad();
    StepResult r = Forward(model->network, *tokens, batch, cfg.train.length_weight, counts);
    r.loss.backward();
    const double comm_before = (*comm)->communication_seconds();
    Status synced = (*comm)->AllReduceGradients(adam.params());
    torch::Tensor sums = torch::tensor(
        {r.loss.item<double>(), r.masked_ce, r.masked_hits, r.residual_ce, r.residual_hits,
         r.length_ce}, torch::kDouble).to(torch::kFloat);
    if (synced.ok()) synced = (*comm)->AllReduceSum({sums});
    if (!synced.ok()) return synced.WithPrefix("step " + std::to_string(step));
    comm_since += (*comm)->communication_seconds() - comm_before;
    const double loss = world > 1 ? sums[0].item<double>() : r.loss.item<double>();
    if (world > 1) {
      r.masked_ce = sums[1].item<double>();
      r.masked_hits = sums[2].item<double>();
      r.residual_ce = sums[3].item<double>();
      r.residual_hits = sums[4].item<double>();
      r.length_ce = sums[5].item<double>();
    }
    if (!std::isfinite(loss)) {
      return Status::Error("step " + std::to_string(step) + ": loss is not finite; stopping (the "
                           "last checkpoint is kept)");
    }
    torch::nn::utils::clip_grad_norm_(adam.params(), cfg.train.grad_clip);
    adam.Step(lr, step);
    average.Update();
    ++step;
    const StepMeans m(r, counts);
    samples_since += cfg.train.batch;
    loss_acc += loss;
    mce += m.masked_ce;
    macc += m.masked_acc;
    rce += m.residual_ce;
    racc += m.residual_acc;
    lce += m.length_ce;
    ++acc_n;
    const auto now = Clock::now();
    if (step % cfg.train.log_every == 0 || step == last) {
      const double secs = std::chrono::duration<double>(now - window_clock).count();
      const double sps = samples_since / std::max(secs, 1e-9);
      const double eta = (last - step) * cfg.train.batch / std::max(sps, 1e-9);
      std::ostringstream line;
      line << "step " << step << "/" << last << " loss " << Fmt(loss_acc / acc_n) << " masked "
           << Fmt(mce / acc_n) << " acc " << Fmt(macc / acc_n, 3) << " residual "
           << Fmt(rce / acc_n) << " acc " << Fmt(racc / acc_n, 3) << " length "
           << Fmt(lce / acc_n) << " lr " << Fmt(lr, 3) << " | " << Fmt(sps, 3)
           << " samples/s, ETA " << static_cast<int>(eta / 60) << " min";
      if (world > 1) line << " | all-reduce " << Fmt(1000 * comm_since / acc_n, 3) << " ms/step";
      log << line.str() << "\n" << std::flush;
      if (!o.quiet) std::cerr << line.str() << "\n";
      window_clock = now;
      samples_since = loss_acc = mce = macc = rce = racc = lce = comm_since = 0;
      acc_n = 0;
    }
    bool stop_early = false;
    if (root && !val_items.empty() && (step % cfg.train.validate_every == 0 || step == last)) {
      double masked = 0;
      log << "validate step " << step << " " << validate(&masked) << "\n" << std::flush;
      if (cfg.train.patience > 0) {
        if (masked < best_masked) {
          best_masked = masked;
          best_step = step;
          since_best = 0;
          WeightAverage::Swapped averaged = average.SwapIn();
          Status s = generator::SaveGeneratorModel(best_path, *model, nullptr, o.half_model,
                                                   {{"trained_steps", std::to_string(step)}});
          if (!s.ok()) return s;
          log << "best so far: step " << step << " -> " << best_path << "\n" << std::flush;
        } else if (++since_best >= cfg.train.patience) {
          log << "early stop at step " << step << ": " << since_best
              << " validations without a better masked cross-entropy than step " << best_step
              << "'s " << Fmt(best_masked) << "\n" << std::flush;
          stop_early = true;
        }
      }
    }
    // Rank 0's clock (and its early stop) decides for every rank.
    RunSchedule::Action action = schedule.AfterStep(step >= last);
    if (stop_early) action = RunSchedule::Action::kStop;
    auto agreed = (*comm)->AgreeOn(static_cast<int>(action));
    if (!agreed.ok()) return agreed.status().WithPrefix("step " + std::to_string(step));
    const auto decided = static_cast<RunSchedule::Action>(*agreed);
    if (decided == RunSchedule::Action::kCheckpoint) {
      Status s = save(false);
      if (!s.ok()) return s;
      if (root) log << "checkpoint step " << step << " -> " << checkpoint_path << "\n" << std::flush;
    } else if (decided == RunSchedule::Action::kStop) {
      if (!stop_early) log << "time budget of " << o.max_minutes << " min used at step " << step << "\n";
      break;
    }
  }
  Status s = save(true);
  if (!s.ok()) return s;
  log << "done: step " << step << ", model " << (root ? model_path : "(rank 0 writes it)");
  if (root && cfg.train.patience > 0 && best_step >= 0) log << " (the best validated: step " << best_step << ")";
  log << "\n";
  if (fine_tune_summary) {
    std::ostringstream summary;
    summary << "held-out " << validation_split << " clips: " << val_items.size() << "\n"
            << "before: " << before << " (" << o.init_from << ")\n"
            << "after:  " << validate() << " (" << model_path << ")\n";
    log << summary.str() << std::flush;
    if (!o.quiet) std::cerr << summary.str();
  }
  return Status::Ok();
}

}  // namespace anyrig::train
