// Strict loading of the weight file: missing, extra and mis-shaped tensors, format version,
// damaged files.
#include "text/weight_file.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace anyrig::text {
namespace {

namespace fs = std::filesystem;

class WeightFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anyrig_weight_file_test_" + std::to_string(getpid()));
    fs::create_directories(dir_);
    file_.format_version = 3;
    file_.attributes["source"] = "test";
    file_.arrays["a/b/matrix"] = FloatArray{{2, 3}, {1, 2, 3, 4, 5, 6}};
    file_.arrays["vector"] = FloatArray{{2}, {-1.5f, 7.0f}};
    file_.tokenizer_model = std::string("\x00\x01model", 7);
    shapes_ = {{"a/b/matrix", {2, 3}}, {"vector", {2}}};
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
  WeightFile file_;
  std::map<std::string, std::vector<int64_t>> shapes_;
};

TEST_F(WeightFileTest, RoundTrips) {
  ASSERT_TRUE(WriteWeightFile(Path("w.h5"), file_).ok());
  auto read = ReadWeightFile(Path("w.h5"), 3, shapes_);
  ASSERT_TRUE(read.ok()) << read.status().message();
  EXPECT_EQ(read->arrays.at("a/b/matrix").values, file_.arrays.at("a/b/matrix").values);
  EXPECT_EQ(read->arrays.at("vector").values, file_.arrays.at("vector").values);
  EXPECT_EQ(read->tokenizer_model, file_.tokenizer_model);
  EXPECT_EQ(read->format_version, 3);
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().filename(), "w.h5") << "temporary file left behind";
  }
}

TEST_F(WeightFileTest, ErrorsNameTheTensor) {
  ASSERT_TRUE(WriteWeightFile(Path("w.h5"), file_).ok());
  auto shapes = shapes_;
  shapes["missing/one"] = {4};
  auto missing = ReadWeightFile(Path("w.h5"), 3, shapes);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("'missing/one' missing"), std::string::npos);

  shapes = shapes_;
  shapes["a/b/matrix"] = {3, 2};
  auto shaped = ReadWeightFile(Path("w.h5"), 3, shapes);
  ASSERT_FALSE(shaped.ok());
  EXPECT_NE(shaped.status().message().find("'a/b/matrix' has shape [2, 3], expected [3, 2]"),
            std::string::npos)
      << shaped.status().message();

  shapes = shapes_;
  shapes.erase("vector");
  auto extra = ReadWeightFile(Path("w.h5"), 3, shapes);
  ASSERT_FALSE(extra.ok());
  EXPECT_NE(extra.status().message().find("unexpected tensor 'vector'"), std::string::npos);

  auto version = ReadWeightFile(Path("w.h5"), 4, shapes_);
  ASSERT_FALSE(version.ok());
  EXPECT_NE(version.status().message().find("format_version 3"), std::string::npos);
}

TEST_F(WeightFileTest, RejectsBadInput) {
  EXPECT_FALSE(ReadWeightFile(Path("none.h5"), 3, shapes_).ok());
  { std::ofstream(Path("text.h5")) << "not hdf5"; }
  EXPECT_FALSE(ReadWeightFile(Path("text.h5"), 3, shapes_).ok());
  file_.arrays["vector"].values.push_back(1.0f);  // 3 values for shape [2]
  EXPECT_FALSE(WriteWeightFile(Path("bad.h5"), file_).ok());
  EXPECT_FALSE(fs::exists(Path("bad.h5")));
  EXPECT_FALSE(WriteWeightFile((dir_ / "no/such/dir/w.h5").string(), file_).ok());
}

// The integrity header (skeleton/integrity_header.h): a truncated, bit-flipped or header-less
// weight file is named before libhdf5 reads it; h5py-style readers still open the file.
TEST_F(WeightFileTest, DamagedFilesAreNamedBeforeHdf5ReadsThem) {
  ASSERT_TRUE(WriteWeightFile(Path("w.h5"), file_).ok());
  const auto size = fs::file_size(Path("w.h5"));
  std::string bytes(size, '\0');
  { std::ifstream(Path("w.h5"), std::ios::binary).read(&bytes[0], size); }
  EXPECT_EQ(bytes.rfind("anyrig-h5 1\nbytes " + std::to_string(size) + "\n", 0), 0u);
  hid_t plain = H5Fopen(Path("w.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(plain, 0) << "the user block hides nothing from libhdf5";
  if (plain >= 0) H5Fclose(plain);

  { std::ofstream(Path("cut.h5"), std::ios::binary) << bytes.substr(0, size - 100); }
  auto cut = ReadWeightFile(Path("cut.h5"), 3, shapes_);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().message().find(Path("cut.h5") + ": truncated: " +
                                        std::to_string(size - 100) + " of the " +
                                        std::to_string(size) + " bytes written"),
            std::string::npos)
      << cut.status().message();

  std::string flipped = bytes;
  flipped[size - 40] ^= 0x10;
  { std::ofstream(Path("flip.h5"), std::ios::binary) << flipped; }
  auto flip = ReadWeightFile(Path("flip.h5"), 3, shapes_);
  ASSERT_FALSE(flip.ok());
  EXPECT_NE(flip.status().message().find("do not match the digest"), std::string::npos)
      << flip.status().message();

  // a plain HDF5 file, as anyrig wrote before the header: the message says how to remake it
  hid_t h5 = H5Fcreate(Path("plain.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(h5, 0);
  H5Fclose(h5);
  auto old = ReadWeightFile(Path("plain.h5"), 3, shapes_);
  ASSERT_FALSE(old.ok());
  EXPECT_NE(old.status().message().find("without anyrig's integrity header"), std::string::npos);
  EXPECT_NE(old.status().message().find("scripts/prepare-text-encoder.sh"), std::string::npos)
      << old.status().message();
}

TEST_F(WeightFileTest, WritesEmbeddingFiles) {
  const std::vector<float> values(2 * 4, 0.5f);
  EXPECT_TRUE(WriteEmbeddingFile(Path("e.h5"), {"a", "b"}, values, 4).ok());
  EXPECT_TRUE(fs::exists(Path("e.h5")));
  EXPECT_FALSE(WriteEmbeddingFile(Path("f.h5"), {"a"}, values, 4).ok());
  EXPECT_FALSE(fs::exists(Path("f.h5")));
}

}  // namespace
}  // namespace anyrig::text
