// The project's HDF5 layer: tensors of every supported type and attributes round trip,
// writes are atomic, lookups of missing paths are quiet, and errors name file and dataset.
#include "tokenizer/hdf5_io.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include "tests/tokenizer/tokenizer_test_util.h"

namespace anyrig::tokenizer {
namespace {

using testing_support::ScopedTempDir;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::unique_ptr<Hdf5Reader> Open(const std::string& path) {
  auto r = Hdf5Reader::Open(path);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return r.ok() ? std::move(r).value() : nullptr;
}

TEST(Hdf5IoTest, TensorsOfEverySupportedTypeRoundTrip) {
  ScopedTempDir dir;
  const std::string path = dir.File("t.h5");
  torch::manual_seed(0);
  std::map<std::string, torch::Tensor> tensors = {
      {"float", torch::randn({3, 4, 5})},
      {"half", torch::randn({7, 2}).to(torch::kHalf)},
      {"int", torch::randint(-1000000, 1000000, {6}, torch::kInt)},
      {"long", torch::tensor({-(int64_t{1} << 40), int64_t{1} << 62, int64_t{0}}, torch::kLong)},
      {"byte", torch::randint(0, 256, {2, 3}, torch::kByte)},
      {"double", torch::randn({4}, torch::kDouble)},
      {"scalar", torch::tensor(2.5f).reshape({})},
      {"empty", torch::zeros({0, 6}, torch::kInt)},
      {"a/b/c/nested", torch::arange(10, torch::kFloat)},
      {"strided", torch::randn({4, 6}).t()},  // not contiguous
  };
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok()) << w.status().message();
    for (const auto& [name, t] : tensors) ASSERT_TRUE((*w)->WriteTensor(name, t).ok()) << name;
    ASSERT_TRUE((*w)->WriteTensor("bool", torch::tensor({true, false, true})).ok());
    ASSERT_TRUE((*w)->Commit().ok());
  }
  auto r = Open(path);
  ASSERT_TRUE(r);
  for (const auto& [name, t] : tensors) {
    auto back = r->ReadTensor(name);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_EQ(back->scalar_type(), t.scalar_type()) << name;
    EXPECT_EQ(back->sizes(), t.sizes()) << name;
    EXPECT_TRUE(torch::equal(*back, t.contiguous())) << name;
  }
  auto b = r->ReadTensor("bool");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->scalar_type(), torch::kByte);  // bools are stored as bytes
  EXPECT_TRUE(torch::equal(*b, torch::tensor({1, 0, 1}, torch::kByte)));
}

TEST(Hdf5IoTest, HalfIsTheIeeeFloat16OtherToolsRead) {
  // Read back through HDF5's own conversion to float: right only if the on-disk type is
  // IEEE binary16 (sign 15, exponent 10..14 with bias 15, mantissa 0..9).
  ScopedTempDir dir;
  const std::string path = dir.File("h.h5");
  const std::vector<float> values = {0.f, 1.f, -2.25f, 0.333251953125f, 65504.f, 6.103515625e-05f};
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteTensor("h", torch::tensor(values).to(torch::kHalf)).ok());
    ASSERT_TRUE((*w)->Commit().ok());
  }
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t dataset = H5Dopen2(file, "h", H5P_DEFAULT);
  ASSERT_GE(dataset, 0);
  const hid_t type = H5Dget_type(dataset);
  EXPECT_EQ(H5Tget_size(type), 2u);
  EXPECT_EQ(H5Tget_ebias(type), 15u);
  std::vector<float> read(values.size());
  ASSERT_GE(H5Dread(dataset, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, read.data()), 0);
  H5Tclose(type);
  H5Dclose(dataset);
  H5Fclose(file);
  for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(read[i], values[i]) << i;
}

TEST(Hdf5IoTest, AttributesRoundTrip) {
  ScopedTempDir dir;
  const std::string path = dir.File("a.h5");
  const std::string multiline = "line one\nline two: with colon\n\ttab";
  const std::string utf8 = "joint \xC3\xA9paule \xE2\x86\x92 hand";
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteString("", "text", multiline).ok());
    ASSERT_TRUE((*w)->WriteString("", "utf8", utf8).ok());
    ASSERT_TRUE((*w)->WriteString("", "empty", "").ok());
    ASSERT_TRUE((*w)->WriteInt("", "big", int64_t{1} << 50).ok());
    ASSERT_TRUE((*w)->WriteInt("", "negative", -7).ok());
    ASSERT_TRUE((*w)->WriteDouble("", "third", 1.0 / 3.0).ok());
    ASSERT_TRUE((*w)->WriteString("group/sub", "name", "inner").ok());  // groups are made
    ASSERT_TRUE((*w)->WriteInt("group", "count", 3).ok());
    ASSERT_TRUE((*w)->WriteTensor("group/sub/data", torch::ones({2})).ok());
    ASSERT_TRUE((*w)->WriteDouble("group/sub/data", "scale", 0.5).ok());  // on a dataset
    ASSERT_TRUE((*w)->Commit().ok());
  }
  auto r = Open(path);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->ReadString("", "text").value(), multiline);
  EXPECT_EQ(r->ReadString("", "utf8").value(), utf8);
  EXPECT_EQ(r->ReadString("", "empty").value(), "");
  EXPECT_EQ(r->ReadInt("", "big").value(), int64_t{1} << 50);
  EXPECT_EQ(r->ReadInt("", "negative").value(), -7);
  EXPECT_EQ(r->ReadDouble("", "third").value(), 1.0 / 3.0);
  EXPECT_EQ(r->ReadDouble("", "negative").value(), -7.0);  // integers read as numbers
  EXPECT_EQ(r->ReadString("group/sub", "name").value(), "inner");
  EXPECT_EQ(r->ReadInt("group", "count").value(), 3);
  EXPECT_EQ(r->ReadDouble("group/sub/data", "scale").value(), 0.5);
  // Wrong kinds and missing ones are errors naming the file and the attribute.
  for (const Status& s : {r->ReadInt("", "text").status(), r->ReadString("", "big").status(),
                          r->ReadDouble("", "text").status(), r->ReadString("", "none").status(),
                          r->ReadInt("no/such/group", "count").status()}) {
    ASSERT_FALSE(s.ok());
    EXPECT_TRUE(Contains(s.message(), path)) << s.message();
  }
  EXPECT_TRUE(Contains(r->ReadInt("", "text").status().message(), "'text' is not an integer"));
  EXPECT_TRUE(Contains(r->ReadString("", "none").status().message(), "'none' missing"));
}

TEST(Hdf5IoTest, ListingsAndLookups) {
  ScopedTempDir dir;
  const std::string path = dir.File("l.h5");
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    for (const char* name : {"net/b/w", "net/a/w", "net/a/bias", "other/x", "top"}) {
      ASSERT_TRUE((*w)->WriteTensor(name, torch::zeros({1})).ok());
    }
    ASSERT_TRUE((*w)->WriteString("emptygroup", "k", "v").ok());
    ASSERT_TRUE((*w)->Commit().ok());
  }
  auto r = Open(path);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->Datasets(),
            (std::vector<std::string>{"net/a/bias", "net/a/w", "net/b/w", "other/x", "top"}));
  EXPECT_EQ(r->Datasets("net"), (std::vector<std::string>{"net/a/bias", "net/a/w", "net/b/w"}));
  EXPECT_EQ(r->Datasets("net/a"), (std::vector<std::string>{"net/a/bias", "net/a/w"}));
  EXPECT_TRUE(r->Datasets("emptygroup").empty());
  EXPECT_TRUE(r->Datasets("nothing/here").empty());
  EXPECT_EQ(r->Children(""), (std::vector<std::string>{"emptygroup", "net", "other", "top"}));
  EXPECT_EQ(r->Children("net"), (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(r->Children("top").empty());  // a dataset has no children
  EXPECT_TRUE(r->Children("nothing").empty());
  EXPECT_TRUE(r->HasObject("net/a"));
  EXPECT_TRUE(r->HasObject("net/a/w"));
  EXPECT_TRUE(r->HasDataset("net/a/w"));
  EXPECT_FALSE(r->HasDataset("net/a"));  // a group
  EXPECT_TRUE(r->HasObject(""));
}

TEST(Hdf5IoTest, MissingNestedPathsAreQuiet) {
  ScopedTempDir dir;
  const std::string path = dir.File("q.h5");
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteTensor("a/b", torch::zeros({1})).ok());
    ASSERT_TRUE((*w)->Commit().ok());
  }
  auto r = Open(path);
  ASSERT_TRUE(r);
  ::testing::internal::CaptureStderr();
  const bool found = r->HasObject("x/y/z") || r->HasObject("a/x/y") || r->HasObject("a/b/c") ||
                     r->HasDataset("x/y") || !r->Datasets("x/y/z").empty() ||
                     !r->Children("a/b/c/d").empty() || r->ReadTensor("x/y/z").ok() ||
                     r->ReadString("x/y", "k").ok() || r->ReadTensor("a/b/c").ok();
  const std::string noise = ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(found);
  EXPECT_EQ(noise, "") << "HDF5 printed its error stack";
  auto missing = r->ReadTensor("x/y/z");
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), path + ": dataset 'x/y/z' missing"))
      << missing.status().message();
}

TEST(Hdf5IoTest, NothingAppearsBeforeCommit) {
  ScopedTempDir dir;
  const std::string path = dir.File("atomic.h5");
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteTensor("x", torch::ones({3})).ok());
    EXPECT_FALSE(std::filesystem::exists(path));
    // Dropped without Commit(): the temporary goes too.
  }
  EXPECT_TRUE(dir.Entries().empty());
  // An existing file is replaced only at Commit().
  testing_support::WriteText(path, "old");
  {
    auto w = Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteTensor("x", torch::ones({3})).ok());
    EXPECT_EQ(testing_support::ReadText(path), "old");
    ASSERT_TRUE((*w)->Commit().ok());
  }
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"atomic.h5"});
  auto r = Open(path);
  ASSERT_TRUE(r);
  EXPECT_TRUE(torch::equal(r->ReadTensor("x").value(), torch::ones({3})));
}

TEST(Hdf5IoTest, WriteErrorsNameTheFile) {
  ScopedTempDir dir;
  auto bad = Hdf5Writer::Create(dir.File("no/such/dir/x.h5"));
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(Contains(bad.status().message(), dir.File("no/such/dir/x.h5")));
  const std::string path = dir.File("w.h5");
  auto w = Hdf5Writer::Create(path);
  ASSERT_TRUE(w.ok());
  const Status type = (*w)->WriteTensor("c", torch::zeros({2}, torch::kComplexFloat));
  ASSERT_FALSE(type.ok());
  EXPECT_TRUE(Contains(type.message(), path + ": tensor 'c' has an unsupported type"));
  ASSERT_TRUE((*w)->WriteTensor("x", torch::zeros({2})).ok());
  const Status twice = (*w)->WriteTensor("x", torch::zeros({2}));
  ASSERT_FALSE(twice.ok());
  EXPECT_TRUE(Contains(twice.message(), "'x'")) << twice.message();
  const Status attr_twice = (*w)->WriteInt("", "n", 1);
  ASSERT_TRUE(attr_twice.ok());
  EXPECT_FALSE((*w)->WriteInt("", "n", 2).ok());
}

TEST(Hdf5IoTest, OpenErrorsNameTheFile) {
  ScopedTempDir dir;
  auto missing = Hdf5Reader::Open(dir.File("none.h5"));
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), dir.File("none.h5")));
  testing_support::WriteText(dir.File("text.h5"), "\x89HDF but not really");
  auto text = Hdf5Reader::Open(dir.File("text.h5"));
  ASSERT_FALSE(text.ok());
  EXPECT_TRUE(Contains(text.status().message(), dir.File("text.h5") + ": not an HDF5 file"));
  // Unsupported dataset types read as errors, not as garbage (a file of another program,
  // upgraded to carry the integrity header).
  const std::string foreign = dir.File("foreign.h5"), path = dir.File("short.h5");
  const hid_t file = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hsize_t dims[1] = {3};
  const hid_t space = H5Screate_simple(1, dims, nullptr);
  const hid_t set =
      H5Dcreate2(file, "int16", H5T_NATIVE_SHORT, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const short values[3] = {1, 2, 3};
  H5Dwrite(set, H5T_NATIVE_SHORT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values);
  H5Dclose(set);
  H5Sclose(space);
  H5Fclose(file);
  ASSERT_TRUE(UpgradeLegacyFile(foreign, path).ok());
  auto r = Open(path);
  ASSERT_TRUE(r);
  auto t = r->ReadTensor("int16");
  ASSERT_FALSE(t.ok());
  EXPECT_TRUE(Contains(t.status().message(), path + ": dataset 'int16' has an unsupported type"))
      << t.status().message();
}

// Writes a small file with a tensor and attributes; returns its bytes.
std::string WriteSmall(const std::string& path) {
  auto w = Hdf5Writer::Create(path);
  EXPECT_TRUE(w.ok());
  EXPECT_TRUE((*w)->WriteTensor("net/w", torch::arange(1000, torch::kFloat)).ok());
  EXPECT_TRUE((*w)->WriteString("", "format", "anyrig-test").ok());
  EXPECT_TRUE((*w)->WriteInt("net", "n", 7).ok());
  EXPECT_TRUE((*w)->Commit().ok());
  return testing_support::ReadText(path);
}

std::string OpenError(const std::string& path) {
  auto r = Hdf5Reader::Open(path);
  EXPECT_FALSE(r.ok()) << path;
  return r.ok() ? std::string() : r.status().message();
}

TEST(Hdf5IntegrityTest, EveryFileCarriesItsLengthAndDigestAndOtherToolsStillReadIt) {
  ScopedTempDir dir;
  const std::string path = dir.File("m.h5");
  const std::string bytes = WriteSmall(path);
  EXPECT_EQ(bytes.substr(0, 12), "anyrig-h5 1\n");
  EXPECT_TRUE(Contains(bytes.substr(0, 512), "bytes " + std::to_string(bytes.size()) + "\n"));
  EXPECT_EQ(bytes.substr(512, 8), "\x89HDF\r\n\x1a\n");  // HDF5's superblock after the user block
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);  // as h5py would
  ASSERT_GE(file, 0);
  EXPECT_GT(H5Lexists(file, "net", H5P_DEFAULT), 0);
  H5Fclose(file);
  auto r = Open(path);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->ReadInt("net", "n").value(), 7);
}

TEST(Hdf5IntegrityTest, TruncatedFlippedOrExtendedFilesNeverReachLibhdf5) {
  ScopedTempDir dir;
  const std::string bytes = WriteSmall(dir.File("good.h5"));
  const std::string n = std::to_string(bytes.size());
  testing_support::WriteText(dir.File("cut.h5"), bytes.substr(0, bytes.size() - 100));
  EXPECT_TRUE(Contains(OpenError(dir.File("cut.h5")),
                       dir.File("cut.h5") + ": truncated: " + std::to_string(bytes.size() - 100) +
                           " of the " + n + " bytes written"));
  testing_support::WriteText(dir.File("long.h5"), bytes + "x");
  EXPECT_TRUE(Contains(OpenError(dir.File("long.h5")), "damaged: " + std::to_string(bytes.size() + 1) +
                                                           " bytes where " + n + " were written"));
  // one bit anywhere after the header: in HDF5's own metadata and in the tensor's data
  for (size_t at : {size_t{513}, size_t{600}, bytes.size() / 2, bytes.size() - 1}) {
    std::string flipped = bytes;
    flipped[at] ^= 0x10;
    testing_support::WriteText(dir.File("flip.h5"), flipped);
    EXPECT_TRUE(Contains(OpenError(dir.File("flip.h5")),
                         "damaged: its contents do not match the digest written with them")) << at;
  }
  std::string header = bytes;
  header.replace(12, 5, "bytez");
  testing_support::WriteText(dir.File("header.h5"), header);
  EXPECT_TRUE(Contains(OpenError(dir.File("header.h5")), "integrity header is unreadable"));
  testing_support::WriteText(dir.File("head_only.h5"), bytes.substr(0, 100));
  EXPECT_TRUE(Contains(OpenError(dir.File("head_only.h5")), "integrity header is unreadable"));
}

TEST(Hdf5IntegrityTest, FilesOfOlderVersionsAreNamedAndUpgradeToTheSameContents) {
  ScopedTempDir dir;
  const std::string old_file = dir.File("old.h5"), upgraded = dir.File("new.h5");
  const hid_t file = H5Fcreate(old_file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t group = H5Gcreate2(file, "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const hsize_t dims[2] = {2, 3};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t set = H5Dcreate2(group, "tokens", H5T_NATIVE_INT32, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const int values[6] = {1, 2, 3, 4, 5, 6};
  H5Dwrite(set, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, values);
  const hid_t scalar = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(file, "layers", H5T_NATIVE_INT64, scalar, H5P_DEFAULT, H5P_DEFAULT);
  const int64_t layers = 3;
  H5Awrite(attr, H5T_NATIVE_INT64, &layers);
  for (hid_t h : {attr}) H5Aclose(h);
  H5Sclose(scalar);
  H5Dclose(set);
  H5Sclose(space);
  H5Gclose(group);
  H5Fclose(file);
  EXPECT_TRUE(Contains(OpenError(old_file), "without anyrig's integrity header"));
  EXPECT_TRUE(Contains(OpenError(old_file), "anyrig model upgrade"));
  ASSERT_TRUE(UpgradeLegacyFile(old_file, upgraded).ok());
  auto r = Open(upgraded);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->ReadInt("", "layers").value(), 3);
  EXPECT_TRUE(torch::equal(r->ReadTensor("clips/tokens").value(),
                           torch::arange(1, 7, torch::kInt).view({2, 3})));
  const Status again = UpgradeLegacyFile(upgraded, dir.File("again.h5"));
  ASSERT_FALSE(again.ok());
  EXPECT_TRUE(Contains(again.message(), "already a current anyrig file")) << again.message();
}

TEST(Hdf5IntegrityTest, FuzzFindingsAreClearErrors) {
  // tests/fuzz/regressions/tokens: a damaged tokens file on which libhdf5 1.10.8 read freed
  // memory (H5O__attr_exists under H5Aexists_by_name), found by tokens_fuzz
  const std::string path = std::string(ANYRIG_SOURCE_DIR) + "/tests/fuzz/regressions/tokens/hdf5_use_after_free.h5";
  EXPECT_TRUE(Contains(OpenError(path), "integrity header")) << OpenError(path);
}

TEST(Hdf5IoTest, HexDigestIsStableAndSensitive) {
  const std::string a = HexDigest("joint0:-1;", 10);
  EXPECT_EQ(a.size(), 16u);
  EXPECT_EQ(a.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(HexDigest("joint0:-1;", 10), a);
  EXPECT_NE(HexDigest("joint0:-1:", 10), a);  // last byte
  EXPECT_NE(HexDigest("Joint0:-1;", 10), a);  // first byte
  EXPECT_NE(HexDigest("joint0:-1;", 9), a);
  EXPECT_NE(HexDigest("joint0:-1;", 10, 1), a);  // seed
}

// Regression test of a fixed bug (tokenizer/hdf5_io.h, HexDigest): documented as FNV-1a 64, but the default seed is
// 1469598103934665603, the FNV offset basis 14695981039346656037 with its last digit lost, so
// no other FNV-1a implementation (a Python peer reading token files) gets the same hashes.
TEST(Hdf5IoTest, HexDigestIsFnv1a64) {
  EXPECT_EQ(HexDigest("", 0), "cbf29ce484222325");
  EXPECT_EQ(HexDigest("a", 1), "af63dc4c8601ec8c");
  EXPECT_EQ(HexDigest("foobar", 6), "85944171f73967e8");
}

}  // namespace
}  // namespace anyrig::tokenizer
