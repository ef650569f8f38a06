// Runs the real `anyrig` binary: exit codes, messages naming file and line, help, and that a
// failed conversion leaves no file behind.
#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/kinematics.h"
#include "tests/app/run_anyrig.h"

namespace anyrig {
namespace {

using testing_support::RunResult;
using testing_support::Slurp;

class CmdBvhTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char templ[] = "/tmp/anyrig_cmd_bvh_XXXXXX";
    ASSERT_NE(mkdtemp(templ), nullptr);
    dir_ = templ;
  }
  void TearDown() override {
    for (const std::string& f : Files()) std::remove((dir_ + "/" + f).c_str());
    rmdir(dir_.c_str());
  }

  // Runs `anyrig ARGS` (arguments single-quoted for the shell).
  RunResult Run(const std::vector<std::string>& args) {
    std::string quoted;
    for (const std::string& a : args) quoted += " '" + a + "'";
    return testing_support::RunAnyrig(quoted, dir_);
  }

  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  std::vector<std::string> Files() const {
    std::vector<std::string> out;
    DIR* d = opendir(dir_.c_str());
    if (d == nullptr) return out;
    while (dirent* e = readdir(d)) {
      const std::string n = e->d_name;
      if (n != "." && n != "..") out.push_back(n);
    }
    closedir(d);
    return out;
  }

  static std::string Rig(const std::string& name) {
    return std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + name;
  }

  std::string dir_;
};

const char* kSmall =
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
    "Xrotation Yrotation\n"
    " JOINT Left Leg\n {\n  OFFSET 1 -5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "  End Site\n  {\n   OFFSET 0 -5 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.05\n"
    "0 10 0 0 0 0 0 0 0\n1 10 0 10 20 30 40 50 60\n";

TEST_F(CmdBvhTest, HelpOnBvhAndEverySubcommand) {
  for (const std::vector<std::string>& args : {std::vector<std::string>{"bvh", "--help"},
                                               {"bvh", "info", "--help"},
                                               {"bvh", "convert", "--help"},
                                               {"bvh", "describe", "-h"},
                                               {"bvh", "profile", "--help"}}) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.exit_code, 0) << args[1];
    EXPECT_NE(r.out.find("usage: anyrig bvh"), std::string::npos) << r.out;
  }
  // Live defaults are printed.
  EXPECT_NE(Run({"bvh", "convert", "--help"})
                .out.find("(default: " + std::to_string(BvhWriteOptions{}.precision) + ")"),
            std::string::npos);
}

TEST_F(CmdBvhTest, UsageErrorsExitTwo) {
  EXPECT_EQ(Run({"bvh"}).exit_code, 2);
  EXPECT_EQ(Run({"bvh", "frobnicate"}).exit_code, 2);
  const RunResult unknown = Run({"bvh", "info", Rig("fox_walk.bvh"), "--bogus"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("unknown option '--bogus'"), std::string::npos) << unknown.err;
  EXPECT_EQ(Run({"bvh", "info"}).exit_code, 2);
  EXPECT_EQ(Run({"bvh", "convert", Rig("fox_walk.bvh")}).exit_code, 2);  // no -o
  const RunResult order =
      Run({"bvh", "convert", Rig("fox_walk.bvh"), "-o", dir_ + "/x.bvh", "--order", "ZZX"});
  EXPECT_EQ(order.exit_code, 2);
  EXPECT_NE(order.err.find("repeats an axis"), std::string::npos) << order.err;
  EXPECT_EQ(
      Run({"bvh", "convert", Rig("fox_walk.bvh"), "-o", dir_ + "/x.bvh", "--fps", "-3"}).exit_code,
      2);
  EXPECT_EQ(Run({"bvh", "convert", Rig("fox_walk.bvh"), "-o"}).exit_code, 2);
  EXPECT_TRUE(Files().empty());
}

TEST_F(CmdBvhTest, InfoOnEveryExampleRig) {
  for (const char* rig :
       {"fox_walk.bvh", "human_accad_walk.bvh", "human_bandai_walk.bvh", "human_cmu_walk.bvh",
        "snake_walk.bvh", "spider_walk.bvh", "trex_walk.bvh"}) {
    const RunResult r = Run({"bvh", "info", Rig(rig)});
    ASSERT_EQ(r.exit_code, 0) << rig << ": " << r.err;
    Result<BvhFile> f = ReadBvhFile(Rig(rig));
    ASSERT_TRUE(f.ok());
    EXPECT_NE(r.out.find("joints:        " + std::to_string(f->skeleton.num_joints()) + " "),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("frames:        " + std::to_string(f->motion.num_frames)),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("height:"), std::string::npos);
    EXPECT_NE(r.out.find("up axis:"), std::string::npos);
    EXPECT_NE(r.out.find("motion root:"), std::string::npos);
  }
}

TEST_F(CmdBvhTest, InfoOnACharacterListsItsMeshesAndClips) {
  const std::string fox = std::string(ANYRIG_SOURCE_DIR) + "/examples/characters/Fox.glb";
  const RunResult r = Run({"bvh", "info", fox, "--clip", "Gallop"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("character:     5 meshes (5 skinned), 6 materials; glTF: Y up, metres"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("clips:         12"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("clip 'Gallop' (14 frames at 24 fps"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("joints:        52"), std::string::npos) << r.out;
}

TEST_F(CmdBvhTest, InfoJointsListsEveryJoint) {
  const std::string path = Write("small.bvh", kSmall);
  const RunResult r = Run({"bvh", "info", path, "--joints"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Left Leg  parent Hips  channels Zrotation Xrotation Yrotation"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("fps:           20"), std::string::npos) << r.out;
}

TEST_F(CmdBvhTest, BadFilesNameFileAndLineAndExitOne) {
  std::string bad = kSmall;
  bad.replace(bad.find("1 10 0 10 20 30 40 50 60"), 24, "1 10 0 10 20 30 40 50");
  const std::string path = Write("bad.bvh", bad);
  for (const char* sub : {"info", "describe"}) {
    const RunResult r = Run({"bvh", sub, path});
    EXPECT_EQ(r.exit_code, 1) << sub;
    EXPECT_NE(r.err.find(path + ":20: frame 1 has 8 numbers, expected 9"), std::string::npos)
        << r.err;
  }
  const RunResult missing = Run({"bvh", "info", dir_ + "/none.bvh"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find(dir_ + "/none.bvh: cannot open"), std::string::npos) << missing.err;
  const std::string binary = Write("binary.bvh", std::string("\0\1\2\3HIERARCHY", 13));
  const RunResult b = Run({"bvh", "info", binary});
  EXPECT_EQ(b.exit_code, 1);
  EXPECT_NE(b.err.find(binary + ":1: binary data"), std::string::npos) << b.err;
}

TEST_F(CmdBvhTest, FailedConvertLeavesNoOutput) {
  std::string bad = kSmall;
  bad.replace(bad.find("Frame Time: 0.05"), 16, "Frame Time: 0");
  const std::string in = Write("bad.bvh", bad);
  const RunResult r = Run({"bvh", "convert", in, "-o", dir_ + "/out.bvh"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(in + ":18: Frame Time must be a positive number"), std::string::npos)
      << r.err;
  // Unwritable destination: the message names it, nothing is left behind.
  const RunResult w =
      Run({"bvh", "convert", Rig("fox_walk.bvh"), "-o", dir_ + "/no/such/dir/out.bvh"});
  EXPECT_EQ(w.exit_code, 1);
  EXPECT_NE(w.err.find(dir_ + "/no/such/dir/out.bvh"), std::string::npos) << w.err;
  EXPECT_EQ(Files(), std::vector<std::string>{"bad.bvh"});
}

TEST_F(CmdBvhTest, ConvertKeepsLayoutAndPositions) {
  const std::string out = dir_ + "/cmu.bvh";
  const RunResult r = Run({"bvh", "convert", Rig("human_cmu_walk.bvh"), "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Result<BvhFile> a = ReadBvhFile(Rig("human_cmu_walk.bvh")), b = ReadBvhFile(out);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->skeleton.names, b->skeleton.names);
  EXPECT_EQ(a->skeleton.channels, b->skeleton.channels);
  const WorldMotion wa = ForwardKinematics(a->skeleton, a->motion),
                    wb = ForwardKinematics(b->skeleton, b->motion);
  ASSERT_EQ(wa.positions.size(), wb.positions.size());
  double worst = 0;
  for (size_t i = 0; i < wa.positions.size(); ++i)
    worst = std::max(worst, (wa.positions[i] - wb.positions[i]).norm());
  EXPECT_LT(worst, 1e-4);
}

TEST_F(CmdBvhTest, ConvertWithOrderAndPortable) {
  const std::string in = Write("small.bvh", kSmall), out = dir_ + "/p.bvh";
  const RunResult r = Run({"bvh", "convert", in, "-o", out, "--order", "zyx", "--portable"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Result<BvhFile> b = ReadBvhFile(out);
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_EQ(b->skeleton.names[1], "Left_Leg");
  EXPECT_EQ(b->skeleton.channels[1],
            (std::vector<Channel>{Channel::kZrotation, Channel::kYrotation, Channel::kXrotation}));
  Result<BvhFile> a = ReadBvhFile(in);
  const WorldMotion wa = ForwardKinematics(a->skeleton, a->motion),
                    wb = ForwardKinematics(b->skeleton, b->motion);
  for (size_t i = 0; i < wa.end_sites.size(); ++i)
    EXPECT_LT((wa.end_sites[i] - wb.end_sites[i]).norm(), 1e-5);
}

// Largest world position difference between two files' motions, relative to the rig size.
double FileWorldError(const std::string& a_path, const std::string& b_path) {
  Result<BvhFile> a = ReadBvhFile(a_path), b = ReadBvhFile(b_path);
  EXPECT_TRUE(a.ok() && b.ok());
  if (!a.ok() || !b.ok()) return 1e300;
  const WorldMotion wa = ForwardKinematics(a->skeleton, a->motion),
                    wb = ForwardKinematics(b->skeleton, b->motion);
  EXPECT_EQ(wa.positions.size(), wb.positions.size());
  if (wa.positions.size() != wb.positions.size()) return 1e300;
  Eigen::AlignedBox3d box;
  double worst = 0;
  for (size_t i = 0; i < wa.positions.size(); ++i) {
    box.extend(wa.positions[i]);
    worst = std::max(worst, (wa.positions[i] - wb.positions[i]).norm());
  }
  return worst / box.diagonal().norm();
}

TEST_F(CmdBvhTest, InfoReportsCanonicalRigFacts) {
  const RunResult r = Run({"bvh", "info", Rig("human_bandai_walk.bvh")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("up axis:       +Y"), std::string::npos) << r.out;
  // joint_Root never moves: Hips carries the translation.
  EXPECT_NE(r.out.find("motion root:   Hips (joint 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("height:        1"), std::string::npos) << r.out;  // 1xx units (cm)
  const RunResult joints = Run({"bvh", "info", Rig("fox_walk.bvh"), "--joints"});
  ASSERT_EQ(joints.exit_code, 0) << joints.err;
  EXPECT_NE(joints.out.find("left"), std::string::npos);  // descriptions name sides
  const RunResult bad = Run({"bvh", "info", Rig("fox_walk.bvh"), "--profiles", dir_ + "/none"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find(dir_ + "/none"), std::string::npos) << bad.err;
}

TEST_F(CmdBvhTest, DescribePrintsOrWritesYamlForEveryJoint) {
  const RunResult r = Run({"bvh", "describe", Rig("spider_walk.bvh")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Result<BvhFile> f = ReadBvhFile(Rig("spider_walk.bvh"));
  ASSERT_TRUE(f.ok());
  for (const std::string& name : f->skeleton.names) {
    if (name != f->skeleton.names[0]) {
      EXPECT_NE(r.out.find("  " + name + ":"), std::string::npos) << name;
    }
  }
  const std::string out = dir_ + "/joints.yaml";
  ASSERT_EQ(Run({"bvh", "describe", Rig("spider_walk.bvh"), "-o", out}).exit_code, 0);
  EXPECT_EQ(Slurp(out), r.out);
}

TEST_F(CmdBvhTest, ProfilePinsAReferenceFrameAndChecksItBeforeWriting) {
  // CMU's T-pose rest, pinned to a standing frame: the profile keeps the unit and the rule that
  // matches this naming, and `bvh info` reads the rig with it.
  const std::string out = dir_ + "/cmu_standing.yaml";
  const RunResult r =
      Run({"bvh", "profile", Rig("human_cmu_walk.bvh"), "--reference-frame", "5", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string yaml = Slurp(out);
  EXPECT_NE(yaml.find("name: \"cmu\""), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("cm_per_unit: 5.644"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("from: pinned"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("euler_order: ZYX"), std::string::npos) << yaml;  // the file's own order
  EXPECT_EQ(yaml.find("RightToe\""), std::string::npos) << "the other naming's rule: " << yaml;
  const RunResult info = Run({"bvh", "info", Rig("human_cmu_walk.bvh"), "--profile", out});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("reference pose: pinned: human_cmu_walk.bvh frame 5"), std::string::npos)
      << info.out;

  // A rig no profile knows: named after the file, with a rule made from its hierarchy.
  const std::string empty = dir_ + "/no_profiles";
  ASSERT_EQ(mkdir(empty.c_str(), 0755), 0);
  const std::string own = dir_ + "/own.yaml";
  const RunResult fresh = Run({"bvh", "profile", Rig("fox_walk.bvh"), "--profiles", empty,
                               "--cm-per-unit", "100", "-o", own});
  rmdir(empty.c_str());
  ASSERT_EQ(fresh.exit_code, 0) << fresh.err;
  EXPECT_NE(Slurp(own).find("name: \"fox_walk\""), std::string::npos) << Slurp(own);
  EXPECT_NE(Slurp(own).find("cm_per_unit: 100"), std::string::npos) << Slurp(own);
  const RunResult with_own = Run({"bvh", "info", Rig("fox_walk.bvh"), "--profile", own});
  ASSERT_EQ(with_own.exit_code, 0) << with_own.err;
  EXPECT_NE(with_own.out.find("rig profile:   fox_walk"), std::string::npos) << with_own.out;

  // Bad requests: nothing written.
  const std::string never = dir_ + "/never.yaml";
  const RunResult past =
      Run({"bvh", "profile", Rig("human_cmu_walk.bvh"), "--reference-frame", "343", "-o", never});
  EXPECT_EQ(past.exit_code, 1);
  EXPECT_NE(past.err.find("past the file's 343 frames"), std::string::npos) << past.err;
  EXPECT_EQ(Run({"bvh", "profile", Rig("fox_walk.bvh"), "--reference-frame", "x", "-o", never})
                .exit_code,
            2);
  EXPECT_EQ(Run({"bvh", "profile", Rig("fox_walk.bvh"), "--cm-per-unit", "-1", "-o", never})
                .exit_code,
            2);
  EXPECT_EQ(Run({"bvh", "profile", Rig("fox_walk.bvh")}).exit_code, 2);  // no -o
  EXPECT_EQ(Run({"bvh", "profile", dir_ + "/none.bvh", "-o", never}).exit_code, 1);
  std::ifstream check(never);
  EXPECT_FALSE(check.good());
}

TEST_F(CmdBvhTest, ConvertViaFeaturesKeepsTheMotion) {
  for (const char* rig : {"human_bandai_walk.bvh", "trex_walk.bvh"}) {
    const std::string out = dir_ + "/vf.bvh";
    const RunResult r = Run({"bvh", "convert", Rig(rig), "-o", out, "--via-features"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("largest joint position change"), std::string::npos) << r.err;
    EXPECT_LT(FileWorldError(Rig(rig), out), 1e-5) << rig;
  }
}

TEST_F(CmdBvhTest, ConvertRootTravelMovesAnInPlaceLoopOnly) {
  const std::string out = dir_ + "/travel.bvh";
  const RunResult r = Run({"bvh", "convert", Rig("fox_walk.bvh"), "-o", out, "--root-travel"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("now travels"), std::string::npos) << r.err;
  auto in = ReadBvhFile(Rig("fox_walk.bvh"));
  auto moved = ReadBvhFile(out);
  ASSERT_TRUE(in.ok() && moved.ok());
  const WorldMotion a = ForwardKinematics(in->skeleton, in->motion);
  const WorldMotion b = ForwardKinematics(moved->skeleton, moved->motion);
  const int last = a.num_frames - 1;
  const double before = (a.position(last, 0) - a.position(0, 0)).norm();
  const double after = (b.position(last, 0) - b.position(0, 0)).norm();
  EXPECT_GT(after, before + 0.5 * 2.06) << "half of the fox rig's height (2.06 units) at least";
  // a captured walk already travels: kept as it is
  const RunResult kept =
      Run({"bvh", "convert", Rig("human_bandai_walk.bvh"), "-o", out, "--root-travel"});
  ASSERT_EQ(kept.exit_code, 0) << kept.err;
  EXPECT_NE(kept.err.find("not an in-place locomotion loop"), std::string::npos) << kept.err;
  EXPECT_LT(FileWorldError(Rig("human_bandai_walk.bvh"), out), 1e-5);
}

TEST_F(CmdBvhTest, ConvertResamplesToFps) {
  const std::string out = dir_ + "/c20.bvh";
  const RunResult r = Run({"bvh", "convert", Rig("human_cmu_walk.bvh"), "-o", out, "--fps", "20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Result<BvhFile> a = ReadBvhFile(Rig("human_cmu_walk.bvh")), b = ReadBvhFile(out);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(b->motion.fps, 20.0, 1e-6);
  const double duration = (a->motion.num_frames - 1) / a->motion.fps;
  // every frame within the duration, and a last one 1% of a frame short of it (skeleton/resample.h):
  // the CMU walk's 343 frames at 1 / 0.008333 fps are 56.998 frames at 20 fps
  EXPECT_EQ(b->motion.num_frames, static_cast<int>(std::floor(duration * 20 + 1e-2)) + 1);
  EXPECT_EQ(b->motion.num_frames, 58);
}

TEST_F(CmdBvhTest, MotionOptionsRejectARigWithoutFrames) {
  std::string rig = kSmall;
  rig = rig.substr(0, rig.find("Frames: 2")) + "Frames: 0\nFrame Time: 0.05\n";
  const std::string in = Write("rig.bvh", rig);
  for (const char* option : {"--fps", "--via-features"}) {
    std::vector<std::string> args = {"bvh", "convert", in, "-o", dir_ + "/out.bvh", option};
    if (std::string(option) == "--fps") args.push_back("30");
    const RunResult r = Run(args);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find(in + ": the file has no motion (Frames: 0)"), std::string::npos) << r.err;
    EXPECT_EQ(Files(), std::vector<std::string>{"rig.bvh"});
  }
  const RunResult info = Run({"bvh", "info", in});
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("a rig without motion"), std::string::npos);
  // Rewriting the rig itself needs no motion.
  EXPECT_EQ(Run({"bvh", "convert", in, "-o", dir_ + "/out.bvh"}).exit_code, 0);
}

TEST_F(CmdBvhTest, WarningsGoToStderr) {
  std::string quirk = kSmall;
  quirk.replace(quirk.find("Frames: 2"), 9, "Frames: 1");
  const std::string in = Write("quirk.bvh", quirk);
  const RunResult r = Run({"bvh", "info", in});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.err.find("warning: " + in + ":17: declares 1 frames but holds 2"), std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace anyrig
