// The C interface of anyrig_spm.so on its own: model building, loading, the buffer protocol.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "text/sentencepiece_tokenizer.h"
#include "text/spm_module_api.h"

namespace anyrig::text {
namespace {

const AnyrigSpmApi& Api() {
  auto module = SpmModule::Get();
  if (!module.ok()) throw std::runtime_error(module.status().message());
  return (*module)->api();
}

TEST(SpmModuleApiTest, BuildsLoadsAndEncodesWithTheBufferProtocol) {
  EXPECT_EQ(Api().version, ANYRIG_SPM_API_VERSION);
  const char* pieces[] = {"<unk>", "\xe2\x96\x81", "x"};
  const float scores[] = {0.0f, -1.0f, -1.0f};
  const int types[] = {ANYRIG_SPM_UNKNOWN, ANYRIG_SPM_NORMAL, ANYRIG_SPM_NORMAL};
  char* model = nullptr;
  size_t model_size = 0;
  char error[256] = "";
  ASSERT_EQ(Api().build_unigram_model(3, pieces, scores, types, "identity", &model, &model_size,
                                      error, sizeof(error)),
            0)
      << error;
  AnyrigSpmProcessor* processor = nullptr;
  ASSERT_EQ(Api().load(model, model_size, &processor, error, sizeof(error)), 0) << error;
  Api().free_buffer(model);

  const std::string text = "xxx x";  // no dummy prefix: the caller adds U+2581
  int32_t ids[2] = {-1, -1};
  size_t count = 0;
  ASSERT_EQ(Api().encode(processor, text.data(), text.size(), ids, 2, &count, error, sizeof(error)),
            0);
  EXPECT_EQ(count, 5u);  // x x x U+2581 x: more than the buffer holds; the first two are written
  EXPECT_EQ(ids[0], 2);
  EXPECT_EQ(ids[1], 2);
  std::vector<int32_t> all(count);
  ASSERT_EQ(Api().encode(processor, text.data(), text.size(), all.data(), all.size(), &count, error,
                         sizeof(error)),
            0);
  EXPECT_EQ(all, (std::vector<int32_t>{2, 2, 2, 1, 2}));
  Api().unload(processor);
}

TEST(SpmModuleApiTest, ReportsErrors) {
  char error[256] = "";
  char* model = nullptr;
  size_t size = 0;
  const char* pieces[] = {"<unk>"};
  const float scores[] = {0.0f};
  const int types[] = {ANYRIG_SPM_UNKNOWN};
  EXPECT_NE(Api().build_unigram_model(0, pieces, scores, types, "nfkc", &model, &size, error,
                                      sizeof(error)),
            0);
  EXPECT_NE(Api().build_unigram_model(1, pieces, scores, types, "no-such-rule", &model, &size,
                                      error, sizeof(error)),
            0);
  EXPECT_NE(std::string(error).find("no-such-rule"), std::string::npos) << error;
  AnyrigSpmProcessor* processor = nullptr;
  EXPECT_NE(Api().load("garbage", 7, &processor, error, sizeof(error)), 0);
  EXPECT_NE(std::string(error), "");
}

}  // namespace
}  // namespace anyrig::text
