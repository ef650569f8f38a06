// Runs the real `anyrig tokenize | detokenize | reconstruct | retarget` with a tiny model the
// binary trains: the motions they write (rig, frame rate, length), and for every bad input a
// message naming it, a non-zero exit and no output file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include "skeleton/bvh.h"
#include "skeleton/scene_file.h"
#include "tests/app/tiny_model.h"

namespace anyrig {
namespace {

using testing_support::ExampleRigPath;
using testing_support::RunResult;
using testing_support::ScratchDir;
using testing_support::Slurp;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

class CmdCodecTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing_support::HaveTokenizerCommands()) {
      GTEST_SKIP() << "anyrig built without LibTorch, or no text encoder weights";
    }
  }
  // Runs `anyrig ARGS --model M --threads 1` with the tiny model (trained on first use).
  RunResult Run(std::vector<std::string> args, bool with_model = true) {
    if (with_model) {
      args.insert(args.end(), {"--model", testing_support::TinyModel(0), "--threads", "1"});
    }
    return dir_.Run(args);
  }
  // An example clip cut to `frames` frames (0: a rig file without motion).
  std::string Cut(const std::string& name, int frames) {
    auto bvh = ReadBvhFile(ExampleRigPath(name));
    EXPECT_TRUE(bvh.ok());
    Motion m = bvh->motion;
    m.num_frames = frames;
    m.rotations.resize(static_cast<size_t>(frames) * m.num_joints);
    m.translations.resize(m.rotations.size());
    const std::string path = dir_.File(std::to_string(frames) + "_" + name);
    EXPECT_TRUE(WriteBvhFile(path, bvh->skeleton, m).ok());
    return path;
  }
  static BvhFile Read(const std::string& path) {
    auto f = ReadBvhFile(path);
    EXPECT_TRUE(f.ok()) << f.status().message();
    return f.ok() ? *f : BvhFile{};
  }

  ScratchDir dir_;
};

TEST_F(CmdCodecTest, HelpAndUsageErrors) {
  for (const char* sub : {"tokenize", "retarget"}) {
    const RunResult r = Run({sub, "--help"}, false);
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_TRUE(Contains(r.out, std::string("usage: anyrig ") + sub)) << r.out;
    EXPECT_TRUE(Contains(r.out, "--model MODEL")) << r.out;
    EXPECT_TRUE(Contains(r.out, "models/tokenizer.h5)")) << r.out;  // the live default
    EXPECT_TRUE(Contains(r.out, "--threads")) << r.out;
  }
  // Missing arguments: exit 2 before any model is loaded, nothing written.
  const std::string walk = ExampleRigPath("human_cmu_walk.bvh");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"tokenize", walk}, "-o OUT.h5 is required"},
      {{"detokenize", dir_.File("t.h5"), "-o", dir_.File("o.bvh")},
       "needs TOKENS.h5, --rig and -o"},
      {{"retarget", walk, "-o", dir_.File("o.bvh")}, "needs SRC.bvh, --rig TARGET.bvh and -o"},
      // half a number is no number
      {{"reconstruct", walk, "-o", dir_.File("o.bvh"), "--threads", "2x"},
       "--threads needs a positive integer"},
  };
  for (const Case& c : cases) {
    const RunResult r = Run(c.args, false);
    EXPECT_EQ(r.exit_code, 2) << c.args[0] << ": " << r.err;
    EXPECT_TRUE(Contains(r.err, c.message)) << r.err;
  }
  EXPECT_TRUE(dir_.Entries().empty());
}

TEST_F(CmdCodecTest, TokenizeThenDetokenizeOntoAnotherRig) {
  const std::string tokens = dir_.File("walk.tokens.h5");
  const RunResult t = Run({"tokenize", ExampleRigPath("human_accad_walk.bvh"), "-o", tokens});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_TRUE(Contains(t.err, "wrote " + tokens + ": 31 x 6 tokens")) << t.err;  // 122 frames
  // HDF5 after anyrig's 512-byte integrity header (the user block)
  EXPECT_EQ(Slurp(tokens).substr(0, 10), "anyrig-h5 ");
  EXPECT_EQ(Slurp(tokens).substr(512, 4), "\x89HDF");
  // The clip is named by its file name, never by this machine's path to it.
  EXPECT_NE(Slurp(tokens).find("human_accad_walk.bvh"), std::string::npos);
  EXPECT_EQ(Slurp(tokens).find("|examples|rigs|"), std::string::npos);
  EXPECT_EQ(Slurp(tokens).find("/examples/rigs/"), std::string::npos);

  const BvhFile source = Read(ExampleRigPath("human_accad_walk.bvh"));
  const BvhFile fox = Read(ExampleRigPath("fox_walk.bvh"));
  const std::string out = dir_.File("fox.bvh");
  const RunResult d =
      Run({"detokenize", tokens, "--rig", ExampleRigPath("fox_walk.bvh"), "-o", out});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const BvhFile decoded = Read(out);
  EXPECT_EQ(decoded.skeleton.names, fox.skeleton.names);
  EXPECT_EQ(decoded.skeleton.channels, fox.skeleton.channels);
  // The source's frame rate and frame count.
  EXPECT_NEAR(decoded.motion.fps, source.motion.fps, 1e-3);
  EXPECT_EQ(decoded.motion.num_frames, source.motion.num_frames);

  // Onto a rig file without motion, at another frame rate (as many frames as span the
  // source's 183 at 30 fps), picking the clip by its path (the file names it by file name).
  const std::string spider_rig = Cut("spider_walk.bvh", 0);
  const std::string spider = dir_.File("spider24.bvh");
  const RunResult f = Run({"detokenize", tokens, "--rig", spider_rig, "-o", spider, "--fps", "24",
                           "--clip", ExampleRigPath("human_accad_walk.bvh")});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const BvhFile decoded24 = Read(spider);
  EXPECT_EQ(decoded24.skeleton.names, Read(spider_rig).skeleton.names);
  EXPECT_NEAR(decoded24.motion.fps, 24, 1e-3);
  EXPECT_EQ(decoded24.motion.num_frames, 146);

  const RunResult bad_clip = Run({"detokenize", tokens, "--rig", ExampleRigPath("fox_walk.bvh"),
                                  "-o", dir_.File("x.bvh"), "--clip", "nothing.bvh"});
  EXPECT_EQ(bad_clip.exit_code, 1);
  EXPECT_TRUE(Contains(bad_clip.err, "no clip 'nothing.bvh'")) << bad_clip.err;
  const std::vector<std::string> entries = dir_.Entries();
  EXPECT_EQ(std::count(entries.begin(), entries.end(), "x.bvh"), 0);
}

TEST_F(CmdCodecTest, ReconstructAndRetarget) {
  const BvhFile snake = Read(ExampleRigPath("snake_walk.bvh"));
  const std::string out = dir_.File("snake.bvh");
  const RunResult r = Run({"reconstruct", ExampleRigPath("snake_walk.bvh"), "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const BvhFile back = Read(out);
  EXPECT_EQ(back.skeleton.names, snake.skeleton.names);
  EXPECT_NEAR(back.motion.fps, snake.motion.fps, 1e-3);
  // 21 frames at 24 fps come back as 21 (through 18 at 20 fps, which cover the 0.83 s).
  EXPECT_EQ(back.motion.num_frames, 21);

  const BvhFile cmu = Read(ExampleRigPath("human_cmu_walk.bvh"));
  const BvhFile spider = Read(ExampleRigPath("spider_walk.bvh"));
  const std::string moved = dir_.File("cmu_on_spider.bvh");
  const RunResult t = Run({"retarget", ExampleRigPath("human_cmu_walk.bvh"), "--rig",
                           ExampleRigPath("spider_walk.bvh"), "-o", moved});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const BvhFile result = Read(moved);
  EXPECT_EQ(result.skeleton.names, spider.skeleton.names);
  EXPECT_NEAR(result.motion.fps, cmu.motion.fps, 1e-2);
  EXPECT_GE(result.motion.num_frames, cmu.motion.num_frames - 6);  // 120 fps vs 20 fps grid
  EXPECT_LE(result.motion.num_frames, cmu.motion.num_frames);
  for (const auto& q : result.motion.rotations) ASSERT_TRUE(q.coeffs().allFinite());
}

// A character file in and out: a clip of a .glb reconstructs to BVH, motion retargets onto
// the character and comes back as a copy of it with one more animation of the asked length.
TEST_F(CmdCodecTest, CharactersInAndOut) {
  const std::string fox = std::string(ANYRIG_SOURCE_DIR) + "/examples/characters/Fox.glb";
  const std::string bvh = dir_.File("fox_walk.bvh");
  const RunResult r = Run({"reconstruct", fox, "--clip", "Walk", "-o", bvh});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "clip 'Walk' (26 frames at 24 fps")) << r.err;
  EXPECT_EQ(Read(bvh).motion.num_frames, 26);
  const std::string glb = dir_.File("fox_cmu.glb");
  const RunResult t = Run({"retarget", ExampleRigPath("human_cmu_walk.bvh"), "--rig", fox, "-o", glb});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  auto scene = ReadSceneFile(glb);
  ASSERT_TRUE(scene.ok()) << scene.status().message();
  ASSERT_EQ(scene->clips.size(), 13u);
  EXPECT_EQ(scene->clips.back().name, "retargeted human_cmu_walk");
  EXPECT_EQ(scene->skinned_meshes, 5);
  auto clip = ReadMotionFile(glb, "retargeted human_cmu_walk");
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  const BvhFile cmu = Read(ExampleRigPath("human_cmu_walk.bvh"));
  EXPECT_NEAR(clip->motion.num_frames / clip->motion.fps, cmu.motion.num_frames / cmu.motion.fps, 0.1);
  // Errors: an unknown clip names the clips; a .glb from a BVH rig; nothing written.
  const RunResult unknown = Run({"reconstruct", fox, "--clip", "Moonwalk", "-o", dir_.File("x.bvh")});
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_TRUE(Contains(unknown.err, "no clip named 'Moonwalk' (clips: Attack,")) << unknown.err;
  const RunResult from_bvh =
      Run({"reconstruct", ExampleRigPath("snake_walk.bvh"), "-o", dir_.File("snake.glb")});
  EXPECT_EQ(from_bvh.exit_code, 1);
  EXPECT_TRUE(Contains(from_bvh.err, "a .glb output copies a .glb character")) << from_bvh.err;
  EXPECT_FALSE(std::ifstream(dir_.File("x.bvh")).good());
  EXPECT_FALSE(std::ifstream(dir_.File("snake.glb")).good());
}

TEST_F(CmdCodecTest, EvalReadsAManifestOfRelativeAndAbsolutePaths) {
  // a clip beside the manifest and one named by its absolute path (as scripts write them)
  std::ofstream(dir_.File("fox.bvh")) << Slurp(ExampleRigPath("fox_walk.bvh"));
  const std::string manifest = dir_.File("clips.jsonl");
  std::ofstream(manifest)
      << "{\"file\": \"fox.bvh\", \"species\": \"fox\", \"split\": \"test\"}\n"
      << "{\"file\": \"" << ExampleRigPath("human_accad_walk.bvh")
      << "\", \"species\": \"human\", \"split\": \"test\"}\n";
  const std::string out = dir_.File("report.md");
  const RunResult r = Run({"eval", "tokenizer", "--manifest", manifest, "--split", "test", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(Slurp(out), "| **all** | 2 |")) << Slurp(out);
}

TEST_F(CmdCodecTest, BadClipsAndRigsFailWithoutWritingAnything) {
  const std::string missing = dir_.File("missing.bvh");
  const std::string empty = Cut("fox_walk.bvh", 0), one = Cut("fox_walk.bvh", 1);
  const std::string walk = ExampleRigPath("human_cmu_walk.bvh");
  const std::string tokens = dir_.File("t.h5"), out = dir_.File("out.bvh");
  std::ofstream(dir_.File("text.h5")) << "not tokens\n";
  struct Case {
    std::vector<std::string> args;
    std::string message;
    bool with_model = true;
  };
  const std::vector<Case> cases = {
      {{"tokenize", missing, "-o", tokens}, missing},                         // unknown file
      {{"tokenize", empty, "-o", tokens}, empty + ": 0 frame(s) of motion"},  // Frames: 0
      {{"reconstruct", one, "-o", out}, one + ": 1 frame(s) of motion"},      // one frame
      {{"retarget", walk, "--rig", missing, "-o", out}, missing},             // unknown rig
      {{"detokenize", dir_.File("text.h5"), "--rig", walk, "-o", out},
       dir_.File("text.h5") + ": not an HDF5 file"},
      {{"reconstruct", walk, "-o", out, "--model", dir_.File("none.h5")},
       dir_.File("none.h5"),
       false},
  };
  for (const Case& c : cases) {
    const RunResult r = Run(c.args, c.with_model);
    EXPECT_EQ(r.exit_code, 1) << c.args[0] << " " << c.args[1] << ": " << r.err;
    EXPECT_TRUE(Contains(r.err, c.message)) << r.err;
  }
  // Only the inputs made here exist.
  EXPECT_EQ(dir_.Entries(),
            (std::vector<std::string>{"0_fox_walk.bvh", "1_fox_walk.bvh", "text.h5"}));
}

TEST_F(CmdCodecTest, DamagedModelsAreNamedAndUpgradeRefusesCurrentFiles) {
  const std::string model = Slurp(testing_support::TinyModel(0));
  const std::string cut = dir_.File("cut.h5"), flipped = dir_.File("flipped.h5");
  std::ofstream(cut, std::ios::binary) << model.substr(0, model.size() / 2);
  std::string bits = model;
  bits[bits.size() / 3] ^= 1;
  std::ofstream(flipped, std::ios::binary) << bits;
  const std::string walk = ExampleRigPath("snake_walk.bvh"), out = dir_.File("out.bvh");
  RunResult r = dir_.Run({"reconstruct", walk, "-o", out, "--model", cut, "--threads", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, cut + ": truncated: " + std::to_string(model.size() / 2) + " of the " +
                                  std::to_string(model.size()) + " bytes written")) << r.err;
  r = dir_.Run({"reconstruct", walk, "-o", out, "--model", flipped, "--threads", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, flipped + ": damaged")) << r.err;
  r = dir_.Run({"model", "upgrade", testing_support::TinyModel(0), "-o", dir_.File("up.h5")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, "already a current anyrig file")) << r.err;
  EXPECT_EQ(dir_.Entries(), (std::vector<std::string>{"cut.h5", "flipped.h5"}));
}

TEST_F(CmdCodecTest, TokensOfAnotherModelAreRefused) {
  const std::string tokens = dir_.File("t.h5"), out = dir_.File("out.bvh");
  ASSERT_EQ(Run({"tokenize", ExampleRigPath("snake_walk.bvh"), "-o", tokens}).exit_code, 0);
  const std::string other = testing_support::TinyModel(1);
  const RunResult r = dir_.Run({"detokenize", tokens, "--rig", ExampleRigPath("fox_walk.bvh"), "-o",
                                out, "--model", other, "--threads", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, tokens + " was made by another model")) << r.err;
  EXPECT_TRUE(Contains(r.err, "--model")) << r.err;
  EXPECT_EQ(dir_.Entries(), std::vector<std::string>{"t.h5"});
  // With its own model it decodes.
  EXPECT_EQ(
      Run({"detokenize", tokens, "--rig", ExampleRigPath("fox_walk.bvh"), "-o", out}).exit_code, 0);
}

}  // namespace
}  // namespace anyrig
