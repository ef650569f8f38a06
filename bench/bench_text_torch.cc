// Sentence encoder throughput (sentences per second) at batch 1 and 64 on one and two
// threads, on the manifest's captions. scripts/bench-text.sh runs it next to the JavaScript
// package (scripts/bench_text_js.cjs) on the same machine and sentences.
//   bench_text_torch [MANIFEST] [COUNT]
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "text/sentence_encoder.h"

namespace {

std::vector<std::string> Captions(const std::string& manifest, size_t count) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  std::ifstream in(manifest);
  std::string line;
  while (std::getline(in, line) && out.size() < count) {
    if (line.empty()) continue;
    const nlohmann::json clip = nlohmann::json::parse(line);  // must outlive the loop
    for (const auto& c : clip.at("captions")) {
      const std::string caption = c.get<std::string>();
      if (seen.insert(caption).second && out.size() < count) out.push_back(caption);
    }
  }
  return out;
}

double SentencesPerSecond(anyrig::text::SentenceEncoder& encoder,
                          const std::vector<std::string>& sentences, int batch) {
  auto run = [&](size_t limit) {
    for (size_t start = 0; start < limit; start += batch) {
      const size_t end = std::min(limit, start + batch);
      auto e = encoder.EmbedUncached({sentences.begin() + start, sentences.begin() + end});
      if (!e.ok()) std::abort();
    }
  };
  run(std::min<size_t>(sentences.size(), batch));  // warm-up
  const size_t n = batch == 1 ? std::min<size_t>(sentences.size(), 128) : sentences.size();
  const auto start = std::chrono::steady_clock::now();
  run(n);
  return n / std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  const std::string manifest =
      argc > 1 ? argv[1] : std::string(ANYRIG_SHARED_DIR) + "/data/manifest.jsonl";
  const size_t count = argc > 2 ? std::stoul(argv[2]) : 512;
  const std::vector<std::string> sentences = Captions(manifest, count);
  if (sentences.empty()) {
    std::fprintf(stderr, "bench_text_torch: no captions in %s\n", manifest.c_str());
    return 1;
  }
  for (int batch : {1, 64}) {
    auto loaded = anyrig::text::SentenceEncoder::Load(anyrig::text::DefaultWeightsPath(),
                                                      {batch, /*cache_capacity=*/0});
    if (!loaded.ok()) {
      std::fprintf(stderr, "bench_text_torch: %s\n", loaded.status().message().c_str());
      return 1;
    }
    if (batch == 1) {
      std::printf("| encoder | batch | threads | sentences/s |\n|---|---|---|---|\n");
    }
    for (int threads : {1, 2}) {
      anyrig::text::SetTorchThreads(threads);
      std::printf("| LibTorch (anyrig) | %d | %d | %.1f |\n", batch, threads,
                  SentencesPerSecond(**loaded, sentences, batch));
      std::fflush(stdout);
    }
  }
  std::printf("(%zu captions from %s)\n", sentences.size(), manifest.c_str());
  return 0;
}
