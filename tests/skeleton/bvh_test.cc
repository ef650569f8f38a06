#include "skeleton/bvh.h"

#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "skeleton/kinematics.h"
#include "skeleton/manifest.h"
#include "skeleton/rotation.h"

namespace anyrig {
namespace {

// EXPECT_CONTAINS(text, part): the message shows the whole text when `part` is missing.
::testing::AssertionResult ContainsText(const char* text_expr, const char* part_expr,
                                        const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << text_expr << " is \"" << text << "\"\n  which lacks " << part_expr;
}
#define EXPECT_CONTAINS(text, part) EXPECT_PRED_FORMAT2(ContainsText, text, part)

// A 3-joint chain along +Y with an End Site; 2 frames.
const char* kChain =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Spine\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT Head\n"
    "    {\n"
    "      OFFSET 0 5 0\n"
    "      CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "      End Site\n"
    "      {\n"
    "        OFFSET 0 2 0\n"
    "      }\n"
    "    }\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.04\n"
    "1 2 3 0 0 0 0 0 0 0 0 0\n"
    "1 2 3 90 0 0 0 0 0 0 0 0\n";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

BvhFile MustRead(const std::string& text, const BvhReadOptions& options = {}) {
  Result<BvhFile> r = ReadBvhString(text, "test.bvh", options);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return r.ok() ? std::move(r).value() : BvhFile{};
}

// The error message of a file that must fail to read.
std::string ReadError(const std::string& text, const BvhReadOptions& options = {}) {
  Result<BvhFile> r = ReadBvhString(text, "bad.bvh", options);
  EXPECT_FALSE(r.ok());
  return r.ok() ? std::string() : r.status().message();
}

// One joint with the given channel header and one frame line.
std::string OneJoint(const std::string& channels, const std::string& frame) {
  return "HIERARCHY\nROOT A\n{\n OFFSET 1 2 3\n CHANNELS " + channels +
         "\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n" + frame +
         "\n";
}

// Size of a rig: diagonal of the box around joints and End Sites over all frames.
double RigSize(const WorldMotion& w) {
  Eigen::AlignedBox3d box;
  for (const auto& p : w.positions) box.extend(p);
  for (const auto& p : w.end_sites) box.extend(p);
  return box.isEmpty() ? 1.0 : std::max(box.diagonal().norm(), 1e-9);
}

// Largest distance between matching joints and End Sites, relative to the rig size.
double WorldError(const Skeleton& sa, const Motion& ma, const Skeleton& sb, const Motion& mb) {
  const WorldMotion a = ForwardKinematics(sa, ma), b = ForwardKinematics(sb, mb);
  EXPECT_EQ(a.positions.size(), b.positions.size());
  EXPECT_EQ(a.end_sites.size(), b.end_sites.size());
  double worst = 0.0;
  for (size_t i = 0; i < std::min(a.positions.size(), b.positions.size()); ++i) {
    worst = std::max(worst, (a.positions[i] - b.positions[i]).norm());
  }
  for (size_t i = 0; i < std::min(a.end_sites.size(), b.end_sites.size()); ++i) {
    worst = std::max(worst, (a.end_sites[i] - b.end_sites[i]).norm());
  }
  return worst / RigSize(a);
}

// ----------------------------------------------------------------------------------------------
// Reading valid files

TEST(BvhReadTest, ReadsChainHierarchyAndMotion) {
  const BvhFile f = MustRead(kChain);
  const Skeleton& s = f.skeleton;
  ASSERT_EQ(s.num_joints(), 3);
  EXPECT_EQ(s.names, (std::vector<std::string>{"Hips", "Spine", "Head"}));
  EXPECT_EQ(s.parents, (std::vector<int>{-1, 0, 1}));
  EXPECT_EQ(s.offsets[1], Eigen::Vector3d(0, 10, 0));
  ASSERT_EQ(s.channels[0].size(), 6u);
  EXPECT_EQ(s.channels[0][3], Channel::kZrotation);
  ASSERT_EQ(s.end_sites.size(), 1u);
  EXPECT_EQ(s.end_sites[0].parent, 2);
  EXPECT_EQ(s.end_sites[0].offset, Eigen::Vector3d(0, 2, 0));
  EXPECT_EQ(f.motion.num_frames, 2);
  EXPECT_EQ(f.motion.num_joints, 3);
  EXPECT_NEAR(f.motion.fps, 25.0, 1e-9);
  EXPECT_TRUE(f.warnings.empty());
  EXPECT_EQ(f.motion.translation(1, 0), Eigen::Vector3d(1, 2, 3));
  // Joints without position channels get their OFFSET every frame.
  EXPECT_EQ(f.motion.translation(1, 2), Eigen::Vector3d(0, 5, 0));
}

TEST(BvhReadTest, ForwardKinematicsOfReadChainMatchesHandComputation) {
  const BvhFile f = MustRead(kChain);
  const WorldMotion w = ForwardKinematics(f.skeleton, f.motion);
  // Frame 0: straight up from (1,2,3).
  EXPECT_TRUE(w.position(0, 2).isApprox(Eigen::Vector3d(1, 17, 3), 1e-12));
  EXPECT_TRUE(w.end_site(0, 0).isApprox(Eigen::Vector3d(1, 19, 3), 1e-12));
  // Frame 1: root turned 90 degrees about Z: +Y maps to -X.
  EXPECT_TRUE(w.position(1, 1).isApprox(Eigen::Vector3d(-9, 2, 3), 1e-12));
  EXPECT_TRUE(w.end_site(1, 0).isApprox(Eigen::Vector3d(-16, 2, 3), 1e-12));
}

TEST(BvhReadTest, CrlfTabsAndScientificNotationReadLikeLf) {
  std::string text = kChain;
  std::string crlf;
  for (char c : text) {
    if (c == '\n')
      crlf += "\r\n";
    else if (c == ' ')
      crlf += '\t';
    else
      crlf += c;
  }
  crlf = Replace(crlf, "0.04", "4e-2");
  crlf = Replace(crlf, "1\t2\t3\t90", "1.0E0\t+2\t0.3e+1\t9e1");
  const BvhFile a = MustRead(kChain), b = MustRead(crlf);
  EXPECT_EQ(a.skeleton.names, b.skeleton.names);
  EXPECT_NEAR(b.motion.fps, 25.0, 1e-9);
  EXPECT_LT(WorldError(a.skeleton, a.motion, b.skeleton, b.motion), 1e-12);
}

TEST(BvhReadTest, OldMacLineEndingsReadLikeLfAndCountLines) {
  // CR only, as classic Mac OS wrote; Blender and three.js read these files.
  std::string cr = kChain;
  for (char& c : cr) {
    if (c == '\n') c = '\r';
  }
  const BvhFile a = MustRead(kChain), b = MustRead(cr);
  EXPECT_EQ(a.skeleton.names, b.skeleton.names);
  EXPECT_EQ(b.motion.num_frames, a.motion.num_frames);
  EXPECT_LT(WorldError(a.skeleton, a.motion, b.skeleton, b.motion), 1e-12);
  // A CR file's errors name the line as an editor shows it.
  std::string broken = cr.substr(0, cr.find("MOTION"));
  std::string lf_broken = std::string(kChain).substr(0, std::string(kChain).find("MOTION"));
  auto cr_error = ReadBvhString(broken, "cr.bvh");
  auto lf_error = ReadBvhString(lf_broken, "cr.bvh");
  ASSERT_FALSE(cr_error.ok());
  EXPECT_EQ(cr_error.status().message(), lf_error.status().message());
  // A file mixing CR LF and lone CR reads too.
  std::string mixed;
  for (char ch : std::string(kChain)) mixed += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  const size_t motion = mixed.find("MOTION");
  for (size_t i = motion; i < mixed.size(); ++i) {
    if (mixed[i] == '\r' && i + 1 < mixed.size() && mixed[i + 1] == '\n') mixed.erase(i + 1, 1);
  }
  const BvhFile c = MustRead(mixed);
  EXPECT_LT(WorldError(a.skeleton, a.motion, c.skeleton, c.motion), 1e-12);
}

TEST(BvhReadTest, NumbersParseExactlyLikeStrtod) {
  // Short decimals take the fast path, the rest from_chars; both must round like strtod.
  const std::vector<std::string> numbers = {"0.1",
                                            "-0.406207",
                                            "1.87007e-05",
                                            "93.9241",
                                            "1.",
                                            ".5",
                                            "-0",
                                            "+7",
                                            "123456789012345678",
                                            "0.30000000000000004",
                                            "1e-300",
                                            "2.2250738585072014e-308",
                                            "4.9e-324",
                                            "1e22",
                                            "1e23",
                                            "-1.7976931348623157e308",
                                            "3.14159265358979323846264",
                                            "0.000001"};
  for (size_t i = 0; i + 3 <= numbers.size(); i += 3) {
    const std::string frame = numbers[i] + " " + numbers[i + 1] + "\t" + numbers[i + 2];
    const BvhFile f = MustRead(OneJoint("3 Xposition Yposition Zposition", frame));
    for (int k = 0; k < 3; ++k) {
      const double expected = std::strtod(numbers[i + k].c_str(), nullptr);
      EXPECT_EQ(f.motion.translation(0, 0)[k], expected) << numbers[i + k];
    }
  }
}

TEST(BvhReadTest, JointNameIsTheRestOfTheLine) {
  std::string text = Replace(kChain, "JOINT Spine", "JOINT   mixamorig:Left Arm  \t");
  text = Replace(text, "ROOT Hips", "ROOT Hips {");
  text = Replace(text, "{\n  OFFSET 0 0 0", "  OFFSET 0 0 0");
  const BvhFile f = MustRead(text);
  EXPECT_EQ(f.skeleton.names[0], "Hips");
  EXPECT_EQ(f.skeleton.names[1], "mixamorig:Left Arm");
}

TEST(BvhReadTest, UnicodeByteOrderMarkIsSkipped) {
  const BvhFile f = MustRead(std::string("\xEF\xBB\xBF") + kChain);
  EXPECT_EQ(f.skeleton.num_joints(), 3);
}

TEST(BvhReadTest, PositionChannelsReplaceTheOffset) {
  // Bandai style: every joint has position channels whose values replace the OFFSET.
  std::string text =
      Replace(kChain, "CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT Head",
              "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
              "    JOINT Head");
  text = Replace(text, "1 2 3 0 0 0 0 0 0 0 0 0", "1 2 3 0 0 0 0 7 0 0 0 0 0 0 0");
  text = Replace(text, "1 2 3 90 0 0 0 0 0 0 0 0", "1 2 3 0 0 0 4 0 0 0 0 0 0 0 0");
  const BvhFile f = MustRead(text);
  EXPECT_EQ(f.motion.translation(0, 1), Eigen::Vector3d(0, 7, 0));
  EXPECT_EQ(f.motion.translation(1, 1), Eigen::Vector3d(4, 0, 0));
  const WorldMotion w = ForwardKinematics(f.skeleton, f.motion);
  EXPECT_TRUE(w.position(0, 1).isApprox(Eigen::Vector3d(1, 9, 3), 1e-12));  // not 1+10+7
  EXPECT_TRUE(w.position(1, 2).isApprox(Eigen::Vector3d(5, 7, 3), 1e-12));
}

TEST(BvhReadTest, PartialPositionChannelsKeepOtherOffsetComponents) {
  const BvhFile f = MustRead(OneJoint("2 Yposition Xrotation", "9 0"));
  EXPECT_EQ(f.motion.translation(0, 0), Eigen::Vector3d(1, 9, 3));
}

TEST(BvhReadTest, JointWithoutChannelsIsRigid) {
  const std::string text =
      Replace(kChain, "CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT Head",
              "CHANNELS 0\n    JOINT Head");
  const std::string frames = Replace(Replace(text, "1 2 3 0 0 0 0 0 0 0 0 0", "1 2 3 0 0 0 0 0 0"),
                                     "1 2 3 90 0 0 0 0 0 0 0 0", "1 2 3 90 0 0 0 0 0");
  const BvhFile f = MustRead(frames);
  EXPECT_TRUE(f.skeleton.channels[1].empty());
  EXPECT_TRUE(f.motion.rotation(1, 1).isApprox(Eigen::Quaterniond::Identity()));
  // A joint may even have no CHANNELS line at all.
  const BvhFile g = MustRead(Replace(frames, "CHANNELS 0\n", ""));
  EXPECT_TRUE(g.skeleton.channels[1].empty());
}

TEST(BvhReadTest, EulerOrderIsTheListedChannelOrder) {
  // Hand computation: Rz(90) Rx(90) maps +Y to +Z; Rx(90) Rz(90) maps +Y to -X.
  const BvhFile zx = MustRead(OneJoint("2 Zrotation Xrotation", "90 90"));
  const BvhFile xz = MustRead(OneJoint("2 Xrotation Zrotation", "90 90"));
  EXPECT_TRUE((zx.motion.rotation(0, 0) * Eigen::Vector3d::UnitY())
                  .isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE((xz.motion.rotation(0, 0) * Eigen::Vector3d::UnitY())
                  .isApprox(-Eigen::Vector3d::UnitX(), 1e-12));
  EXPECT_TRUE(ForwardKinematics(zx.skeleton, zx.motion)
                  .end_site(0, 0)
                  .isApprox(Eigen::Vector3d(1, 2, 4), 1e-12));
}

TEST(BvhReadTest, EveryEulerOrderMatchesAxisProduct) {
  const double a0 = 30, a1 = -50, a2 = 110;
  for (const char* order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    std::string header = "3";
    for (int i = 0; i < 3; ++i) header += std::string(" ") + order[i] + "rotation";
    const BvhFile f = MustRead(OneJoint(header, "30 -50 110"));
    const int i0 = order[0] - 'X', i1 = order[1] - 'X', i2 = order[2] - 'X';
    // R = R_a0 * R_a1 * R_a2, each a right-handed rotation about the parent axis.
    const Eigen::Matrix3d expected =
        (Eigen::AngleAxisd(a0 * M_PI / 180, Eigen::Vector3d::Unit(i0)) *
         Eigen::AngleAxisd(a1 * M_PI / 180, Eigen::Vector3d::Unit(i1)) *
         Eigen::AngleAxisd(a2 * M_PI / 180, Eigen::Vector3d::Unit(i2)))
            .toRotationMatrix();
    EXPECT_TRUE(f.motion.rotation(0, 0).toRotationMatrix().isApprox(expected, 1e-12)) << order;
  }
}

TEST(BvhReadTest, ZeroFramesIsARigWithoutMotion) {
  std::string text = Replace(kChain, "Frames: 2", "Frames: 0");
  text = text.substr(0, text.find("1 2 3 0"));
  const BvhFile f = MustRead(text);
  EXPECT_EQ(f.motion.num_frames, 0);
  EXPECT_EQ(f.skeleton.num_joints(), 3);
  EXPECT_TRUE(f.warnings.empty());
}

TEST(BvhReadTest, HierarchyOnlyIgnoresMotion) {
  BvhReadOptions options;
  options.read_motion = false;
  const BvhFile f =
      MustRead(std::string(kChain).substr(0, std::string(kChain).find("MOTION")), options);
  EXPECT_EQ(f.skeleton.num_joints(), 3);
  EXPECT_EQ(f.motion.num_frames, 0);
}

TEST(BvhReadTest, HundredThousandNestedJointsWithinLimitsParseIteratively) {
  const int depth = 100000;
  std::string text = "HIERARCHY\n";
  text.reserve(depth * 40);
  for (int j = 0; j < depth; ++j)
    text += (j == 0 ? "ROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 0\n"
                    : "JOINT j" + std::to_string(j) + "\n{\nOFFSET 0 1 0\n");
  text += std::string(depth, '}');
  text += "\nMOTION\nFrames: 0\nFrame Time: 1\n";
  BvhReadOptions options;
  options.max_depth = depth + 1;
  options.max_joints = depth;
  const BvhFile f = MustRead(text, options);
  EXPECT_EQ(f.skeleton.num_joints(), depth);
  EXPECT_EQ(f.skeleton.parents.back(), depth - 2);
}

// ----------------------------------------------------------------------------------------------
// Quirks: tolerated, with a warning naming file and line

TEST(BvhQuirkTest, MoreFrameLinesThanDeclaredAreAllReadWithWarning) {
  // Like the CMU file that declares 3069 frames and holds 3070.
  const BvhFile f = MustRead(Replace(kChain, "Frames: 2", "Frames: 1"));
  EXPECT_EQ(f.motion.num_frames, 2);
  ASSERT_EQ(f.warnings.size(), 1u);
  EXPECT_CONTAINS(f.warnings[0], "test.bvh:22:");
  EXPECT_CONTAINS(f.warnings[0], "declares 1 frames but holds 2");
}

TEST(BvhQuirkTest, FewerFrameLinesThanDeclaredReadWhatIsThere) {
  const BvhFile f = MustRead(Replace(kChain, "Frames: 2", "Frames: 5"));
  EXPECT_EQ(f.motion.num_frames, 2);
  ASSERT_EQ(f.warnings.size(), 1u);
  EXPECT_CONTAINS(f.warnings[0], "declares 5 frames but holds 2");
}

TEST(BvhQuirkTest, BillionDeclaredFramesWithOnePresentAllocatesForOne) {
  std::string text = Replace(kChain, "Frames: 2", "Frames: 1000000000");
  text = text.substr(0, text.rfind("1 2 3 90"));
  const BvhFile f = MustRead(text);
  EXPECT_EQ(f.motion.num_frames, 1);
  EXPECT_LT(f.motion.rotations.capacity(), 1000u);
  ASSERT_EQ(f.warnings.size(), 2u);  // above max_frames, and fewer lines than declared
  EXPECT_CONTAINS(f.warnings[0], "more than max_frames");
}

TEST(BvhQuirkTest, BlankLinesBetweenFramesAreSkipped) {
  const BvhFile f = MustRead(
      Replace(kChain, "0 0 0 0 0 0 0 0 0\n1 2 3 90", "0 0 0 0 0 0 0 0 0\n\n  \t\n1 2 3 90"));
  EXPECT_EQ(f.motion.num_frames, 2);
  EXPECT_TRUE(f.warnings.empty());
}

// ----------------------------------------------------------------------------------------------
// Bad input: an error naming file, line and what was expected

TEST(BvhErrorTest, EmptyFile) {
  EXPECT_CONTAINS(ReadError(""), "bad.bvh:1: empty file, expected HIERARCHY");
}

TEST(BvhErrorTest, BinaryFile) {
  const std::string binary(
      "\x7f"
      "ELF\x02\x01\x01\x00\x00\x00\n\xff\xfe",
      14);
  EXPECT_CONTAINS(ReadError(binary), "bad.bvh:1: binary data");
}

// tests/fuzz/regressions/bvh (scripts/fuzz.sh): "JOINT Rooo\t{\t{" read as a joint named
// "Rooo\t{" that the writer wrote back as a name and a brace, so the file did not read again.
TEST(BvhErrorTest, AJointNameWithABraceIsAnError) {
  const std::string path =
      std::string(ANYRIG_SOURCE_DIR) + "/tests/fuzz/regressions/bvh/joint_name_with_brace.bvh";
  Result<BvhFile> r = ReadBvhFile(path);
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.status().message(), path + ":6: joint name 'Rooo\\x09{' holds a brace");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "JOINT Spine", "JOINT Sp}ine")),
                  "joint name 'Sp}ine' holds a brace");
}

// Bytes of the file that an error quotes reach the terminal escaped, never raw.
TEST(BvhErrorTest, QuotedBytesAreEscaped) {
  const std::string message = ReadError("HIERARCHY\nROOT \x1b[31mred\xff\n");
  EXPECT_CONTAINS(message, "\\x1b[31mred\\xff");
  for (unsigned char c : message) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << static_cast<int>(c);
}

TEST(BvhErrorTest, NotABvhFile) {
  EXPECT_CONTAINS(ReadError("hello world\n"), "bad.bvh:1: expected HIERARCHY, found 'hello'");
}

TEST(BvhErrorTest, TruncatedInsideHierarchy) {
  const std::string text = std::string(kChain).substr(0, std::string(kChain).find("JOINT Head"));
  EXPECT_CONTAINS(ReadError(text), "file ends inside the hierarchy");
  EXPECT_CONTAINS(ReadError(text), "bad.bvh:10:");
}

TEST(BvhErrorTest, TruncatedInsideOffset) {
  const std::string text = std::string(kChain).substr(0, std::string(kChain).find("10 0") + 3);
  EXPECT_CONTAINS(ReadError(text), "bad.bvh:8: file ends where an OFFSET value was expected");
}

TEST(BvhErrorTest, TruncatedBeforeMotion) {
  const std::string text = std::string(kChain).substr(0, std::string(kChain).find("MOTION"));
  EXPECT_CONTAINS(ReadError(text), "expected MOTION");
}

TEST(BvhErrorTest, TruncatedAfterFramesLine) {
  const std::string text = std::string(kChain).substr(0, std::string(kChain).find("Frame Time"));
  EXPECT_CONTAINS(ReadError(text), "bad.bvh:23: expected 'Frame Time:', found end of file");
}

TEST(BvhErrorTest, MissingClosingBrace) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "    }\n  }\n}\n", "    }\n  }\n")),
                  "bad.bvh:20: expected OFFSET, CHANNELS, JOINT, End Site or '}', found 'MOTION'");
}

TEST(BvhErrorTest, MissingOpeningBrace) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "JOINT Head\n    {\n", "JOINT Head\n")),
                  "bad.bvh:11: expected '{' after joint 'Head', found 'OFFSET'");
}

TEST(BvhErrorTest, ExtraClosingBrace) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "}\nMOTION", "}\n}\nMOTION")),
                  "bad.bvh:21: expected MOTION after the hierarchy, found '}'");
}

TEST(BvhErrorTest, ChannelCountLargerThanNamesListed) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT",
                                    "CHANNELS 4 Zrotation Xrotation Yrotation\n    JOINT")),
                  "bad.bvh:10: CHANNELS declares 4 channels but channel 4 is 'JOINT'");
}

TEST(BvhErrorTest, ChannelCountOutOfRange) {
  EXPECT_CONTAINS(ReadError(OneJoint("7 Xrotation", "0")),
                  "bad.bvh:5: expected a channel count 0..6");
  EXPECT_CONTAINS(ReadError(OneJoint("x Xrotation", "0")), "found 'x'");
}

TEST(BvhErrorTest, UnknownOrRepeatedChannel) {
  EXPECT_CONTAINS(ReadError(OneJoint("1 Wrotation", "0")),
                  "bad.bvh:5: CHANNELS declares 1 channels but channel 1 is 'Wrotation'");
  EXPECT_CONTAINS(ReadError(OneJoint("2 Xrotation Xrotation", "0 0")),
                  "bad.bvh:5: channel Xrotation listed twice in joint 'A'");
}

TEST(BvhErrorTest, FrameWithTooFewNumbers) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "1 2 3 90 0 0 0 0 0 0 0 0", "1 2 3 90 0 0 0 0 0 0 0")),
                  "bad.bvh:25: frame 1 has 11 numbers, expected 12");
}

TEST(BvhErrorTest, FrameWithTooManyNumbers) {
  EXPECT_CONTAINS(
      ReadError(Replace(kChain, "1 2 3 0 0 0 0 0 0 0 0 0", "1 2 3 0 0 0 0 0 0 0 0 0 5")),
      "bad.bvh:24: frame 0 has 13 numbers, expected 12");
}

TEST(BvhErrorTest, NanAndInfinityInFrames) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "1 2 3 90", "1 2 nan 90")),
                  "bad.bvh:25: frame 1 value 3 is not finite: 'nan'");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "1 2 3 90", "1 2 3 -inf")),
                  "bad.bvh:25: frame 1 value 4 is not finite");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "1 2 3 90", "1 2 3 1e999")), "is not finite");
}

TEST(BvhErrorTest, NanInOffset) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "OFFSET 0 10 0", "OFFSET 0 NaN 0")),
                  "bad.bvh:8: an OFFSET value is not finite: 'NaN'");
}

TEST(BvhErrorTest, NonNumericTokenInFrame) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "1 2 3 90", "1 2 3 9O")),
                  "bad.bvh:25: frame 1 value 4 is not a number: '9O'");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "1 2 3 90", "1 2 3, 90")),
                  "value 3 is not a number: '3,'");
}

TEST(BvhErrorTest, ZeroOrNegativeFrameTime) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "Frame Time: 0.04", "Frame Time: 0")),
                  "bad.bvh:23: Frame Time must be a positive number of seconds, found '0'");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "Frame Time: 0.04", "Frame Time: -0.04")),
                  "found '-0.04'");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "Frame Time: 0.04", "Frame Time: fast")),
                  "expected a number after 'Frame Time:', found 'fast'");
}

TEST(BvhErrorTest, NegativeFrameCount) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "Frames: 2", "Frames: -2")),
                  "bad.bvh:22: expected a frame count after 'Frames:', found '-2'");
}

TEST(BvhErrorTest, DuplicateJointNames) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "JOINT Head", "JOINT Spine")),
                  "bad.bvh:10: duplicate joint name 'Spine' (first at line 6)");
}

TEST(BvhErrorTest, HundredThousandNestedJointsHitMaxDepth) {
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n";
  for (int j = 0; j < 100000; ++j) text += "JOINT j" + std::to_string(j) + "\n{\nOFFSET 0 1 0\n";
  EXPECT_CONTAINS(ReadError(text), "hierarchy nested deeper than max_depth 1024");
}

TEST(BvhErrorTest, TooManyJoints) {
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n";
  for (int j = 0; j < 10; ++j) text += "JOINT j" + std::to_string(j) + "\n{\nOFFSET 0 1 0\n}\n";
  text += "}\nMOTION\nFrames: 0\nFrame Time: 1\n";
  BvhReadOptions options;
  options.max_joints = 5;
  EXPECT_CONTAINS(ReadError(text, options), "bad.bvh:21: more than max_joints 5 joints");
}

TEST(BvhErrorTest, TooManyFrames) {
  BvhReadOptions options;
  options.max_frames = 1;
  EXPECT_CONTAINS(ReadError(kChain, options), "bad.bvh:25: more than max_frames 1 frames");
}

// Resource bounds: a 100 MB line is an error or a correct result, its message quotes a few
// dozen bytes of it, and nothing beyond the text and one line's numbers is held.
TEST(BvhBoundsTest, AHundredMegabyteFrameLineIsAnErrorThatQuotesLittle) {
  std::string line;
  line.reserve(100 << 20);
  while (line.size() < (100u << 20)) line += "0.5 ";
  const std::string message = ReadError(Replace(kChain, "1 2 3 90 0 0 0 0 0 0 0 0", line));
  EXPECT_CONTAINS(message, "bad.bvh:25: frame 1 has 26214400 numbers");
  EXPECT_LT(message.size(), 300u) << message.substr(0, 300);
}

TEST(BvhBoundsTest, AHundredMegabyteJointNameOrNumberIsAnErrorOrACorrectResult) {
  const std::string name(100 << 20, 'n');
  Result<BvhFile> r = ReadBvhString(Replace(kChain, "JOINT Head", "JOINT " + name), "big.bvh");
  if (r.ok()) {
    EXPECT_EQ(r->skeleton.names[2], name);
  } else {
    EXPECT_LT(r.status().message().size(), 300u);
  }
  const std::string digits(100 << 20, '7');
  const std::string message = ReadError(Replace(kChain, "1 2 3 90", "1 2 3 " + digits));
  EXPECT_CONTAINS(message, "bad.bvh:25: frame 1 value 4 is not finite");
  EXPECT_LT(message.size(), 300u) << message.substr(0, 300);
}

TEST(BvhErrorTest, SecondRoot) {
  const std::string chain = kChain;
  const std::string hierarchy = chain.substr(10, chain.find("MOTION") - 10);
  EXPECT_CONTAINS(ReadError(chain.substr(0, chain.find("MOTION")) +
                            Replace(hierarchy, "Hips", "Other") + "MOTION\n"),
                  "bad.bvh:21: second ROOT; only one root hierarchy is supported");
}

TEST(BvhErrorTest, MissingOffset) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "    OFFSET 0 10 0\n", "")),
                  "joint 'Spine' has no OFFSET (block opened at line 7)");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "        OFFSET 0 2 0\n", "")),
                  "End Site has no OFFSET");
}

TEST(BvhErrorTest, EndSiteWithChannelsOrChildren) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "OFFSET 0 2 0", "OFFSET 0 2 0 CHANNELS 1 Xrotation")),
                  "bad.bvh:16: End Site cannot have CHANNELS");
  EXPECT_CONTAINS(ReadError(Replace(kChain, "OFFSET 0 2 0", "OFFSET 0 2 0\nJOINT X")),
                  "bad.bvh:17: JOINT inside an End Site");
}

TEST(BvhErrorTest, MissingJointName) {
  EXPECT_CONTAINS(ReadError(Replace(kChain, "JOINT Head", "JOINT")),
                  "bad.bvh:10: expected a joint name after JOINT");
}

TEST(BvhErrorTest, MissingFile) {
  Result<BvhFile> r = ReadBvhFile("/nonexistent/walk.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.status().message(), "/nonexistent/walk.bvh: cannot open");
}

TEST(BvhErrorTest, EveryTruncationFailsCleanlyOrReadsFewerFrames) {
  // Cutting the file anywhere either errors with a file:line message or (inside the frame
  // block, at a line boundary) reads the complete frames before the cut.
  const std::string text = kChain;
  for (size_t cut = 0; cut < text.size(); ++cut) {
    Result<BvhFile> r = ReadBvhString(text.substr(0, cut), "cut.bvh");
    if (r.ok()) {
      EXPECT_GT(cut, text.find("0.04")) << cut;
      EXPECT_LE(r->motion.num_frames, 2);
    } else {
      EXPECT_CONTAINS(r.status().message(), "cut.bvh:") << cut;
    }
  }
}

// ----------------------------------------------------------------------------------------------
// Writing

std::vector<std::string> ExampleRigs() {
  std::vector<std::string> out;
  const std::string dir = std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs";
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return out;
  while (dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name.size() > 4 && name.substr(name.size() - 4) == ".bvh") out.push_back(dir + "/" + name);
  }
  closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

TEST(BvhWriteTest, KeepLayoutRoundTripsExampleRigs) {
  const std::vector<std::string> rigs = ExampleRigs();
  ASSERT_GE(rigs.size(), 7u);
  for (const std::string& path : rigs) {
    Result<BvhFile> a = ReadBvhFile(path);
    ASSERT_TRUE(a.ok()) << a.status().message();
    Result<BvhFile> b = ReadBvhString(WriteBvhString(a->skeleton, a->motion), "rewritten");
    ASSERT_TRUE(b.ok()) << b.status().message();
    EXPECT_EQ(a->skeleton.names, b->skeleton.names) << path;
    EXPECT_EQ(a->skeleton.parents, b->skeleton.parents) << path;
    EXPECT_EQ(a->skeleton.channels, b->skeleton.channels) << path;
    ASSERT_EQ(a->skeleton.end_sites.size(), b->skeleton.end_sites.size()) << path;
    for (size_t e = 0; e < a->skeleton.end_sites.size(); ++e) {
      EXPECT_EQ(a->skeleton.end_sites[e].parent, b->skeleton.end_sites[e].parent);
      EXPECT_TRUE(a->skeleton.end_sites[e].offset.isApprox(b->skeleton.end_sites[e].offset, 1e-6));
    }
    for (int j = 0; j < a->skeleton.num_joints(); ++j) {
      EXPECT_LT((a->skeleton.offsets[j] - b->skeleton.offsets[j]).norm(),
                1e-6 * (1 + a->skeleton.offsets[j].norm()));
    }
    EXPECT_NEAR(a->motion.fps, b->motion.fps, 1e-6 * a->motion.fps);
    EXPECT_EQ(a->motion.num_frames, b->motion.num_frames);
    EXPECT_LT(WorldError(a->skeleton, a->motion, b->skeleton, b->motion), 1e-6) << path;
  }
}

TEST(BvhWriteTest, PortableLayoutHasUniqueNamesAndPositionsOnlyWhereAnimated) {
  const std::string path = std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/human_bandai_walk.bvh";
  Result<BvhFile> a = ReadBvhFile(path);
  ASSERT_TRUE(a.ok()) << a.status().message();
  BvhWriteOptions portable;
  portable.keep_layout = false;
  Result<BvhFile> b = ReadBvhString(WriteBvhString(a->skeleton, a->motion, portable), "portable");
  ASSERT_TRUE(b.ok()) << b.status().message();
  int with_positions = 0;
  for (int j = 0; j < b->skeleton.num_joints(); ++j) {
    if (b->skeleton.HasPositionChannels(j)) {
      ++with_positions;
      EXPECT_EQ(b->skeleton.offsets[j], Eigen::Vector3d::Zero()) << b->skeleton.names[j];
    }
    EXPECT_EQ(b->skeleton.channels[j].size(), b->skeleton.HasPositionChannels(j) ? 6u : 3u);
  }
  // Bandai gives all 22 joints position channels; only the root and Hips actually move.
  EXPECT_GE(with_positions, 1);
  EXPECT_LT(with_positions, a->skeleton.num_joints() / 2);
  EXPECT_LT(WorldError(a->skeleton, a->motion, b->skeleton, b->motion), 1e-6);
}

TEST(BvhWriteTest, PortableNamesHaveNoSpacesAndStayUnique) {
  std::string text = Replace(kChain, "JOINT Spine", "JOINT Left Arm");
  text = Replace(text, "JOINT Head", "JOINT Left_Arm");
  const BvhFile a = MustRead(text);
  BvhWriteOptions portable;
  portable.keep_layout = false;
  const BvhFile b = MustRead(WriteBvhString(a.skeleton, a.motion, portable));
  EXPECT_EQ(b.skeleton.names, (std::vector<std::string>{"Hips", "Left_Arm", "Left_Arm_2"}));
  EXPECT_LT(WorldError(a.skeleton, a.motion, b.skeleton, b.motion), 1e-9);
}

TEST(BvhWriteTest, EulerOrderOverrideKeepsWorldPositions) {
  for (const std::string& path : ExampleRigs()) {
    Result<BvhFile> a = ReadBvhFile(path);
    ASSERT_TRUE(a.ok()) << a.status().message();
    for (bool keep : {true, false}) {
      BvhWriteOptions options;
      options.euler_order = "XYZ";
      options.keep_layout = keep;
      Result<BvhFile> b = ReadBvhString(WriteBvhString(a->skeleton, a->motion, options), "xyz");
      ASSERT_TRUE(b.ok()) << b.status().message();
      for (int j = 0; j < b->skeleton.num_joints(); ++j) {
        const std::vector<Channel>& c = b->skeleton.channels[j];
        ASSERT_GE(c.size(), 3u);
        EXPECT_EQ(c[c.size() - 3], Channel::kXrotation);
        EXPECT_EQ(c[c.size() - 1], Channel::kZrotation);
      }
      EXPECT_LT(WorldError(a->skeleton, a->motion, b->skeleton, b->motion), 1e-6) << path;
    }
  }
}

TEST(BvhWriteTest, TranslationWithoutPositionChannelsIsFoldedIntoParent) {
  // Head has no position channels, but the motion moves it from +Y to +Z of Spine (a
  // retargeted or generated motion): the written file turns Spine so the bone points there.
  BvhFile a = MustRead(kChain);
  a.motion.translation(1, 2) = Eigen::Vector3d(0, 0, 5);
  const BvhFile b = MustRead(WriteBvhString(a.skeleton, a.motion));
  EXPECT_EQ(b.skeleton.channels, a.skeleton.channels);
  const WorldMotion wa = ForwardKinematics(a.skeleton, a.motion);
  const WorldMotion wb = ForwardKinematics(b.skeleton, b.motion);
  for (int t = 0; t < 2; ++t) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_LT((wa.position(t, j) - wb.position(t, j)).norm(), 1e-5) << t << " " << j;
    }
  }
  EXPECT_TRUE(wb.position(1, 2).isApprox(Eigen::Vector3d(-9, 2, 8), 1e-6));
}

TEST(BvhWriteTest, PartialRotationChannelsRoundTrip) {
  const BvhFile a = MustRead(OneJoint("2 Yrotation Xposition", "33 4"));
  const BvhFile b = MustRead(WriteBvhString(a.skeleton, a.motion));
  EXPECT_EQ(a.skeleton.channels, b.skeleton.channels);
  EXPECT_LT(WorldError(a.skeleton, a.motion, b.skeleton, b.motion), 1e-9);
}

TEST(BvhWriteTest, ZeroFrameRigRoundTrips) {
  std::string text = Replace(kChain, "Frames: 2", "Frames: 0");
  text = text.substr(0, text.find("1 2 3 0"));
  const BvhFile a = MustRead(text);
  for (bool keep : {true, false}) {
    BvhWriteOptions options;
    options.keep_layout = keep;
    const BvhFile b = MustRead(WriteBvhString(a.skeleton, a.motion, options));
    EXPECT_EQ(b.motion.num_frames, 0);
    EXPECT_EQ(b.skeleton.offsets, a.skeleton.offsets);
  }
}

std::string TempDir() {
  char templ[] = "/tmp/anyrig_bvh_test_XXXXXX";
  const char* dir = mkdtemp(templ);
  EXPECT_NE(dir, nullptr);
  return dir ? dir : "/tmp";
}

std::vector<std::string> ListDir(const std::string& dir) {
  std::vector<std::string> out;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return out;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] != '.') out.push_back(e->d_name);
  }
  closedir(d);
  return out;
}

TEST(BvhWriteTest, WriteFileIsAtomicAndLeavesNoTemporary) {
  const std::string dir = TempDir();
  const BvhFile a = MustRead(kChain);
  const std::string path = dir + "/out.bvh";
  ASSERT_TRUE(WriteBvhFile(path, a.skeleton, a.motion).ok());
  EXPECT_EQ(ListDir(dir), (std::vector<std::string>{"out.bvh"}));
  Result<BvhFile> b = ReadBvhFile(path);
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_EQ(b->skeleton.names, a.skeleton.names);
  std::remove(path.c_str());
  rmdir(dir.c_str());
}

TEST(BvhWriteTest, UnwritableFolderIsAnErrorNamingThePath) {
  const BvhFile a = MustRead(kChain);
  const Status s = WriteBvhFile("/nonexistent_dir/out.bvh", a.skeleton, a.motion);
  ASSERT_FALSE(s.ok());
  EXPECT_CONTAINS(s.message(), "/nonexistent_dir/out.bvh");
  if (geteuid() != 0) {  // root ignores directory permissions
    const std::string dir = TempDir();
    chmod(dir.c_str(), 0500);
    EXPECT_FALSE(WriteBvhFile(dir + "/out.bvh", a.skeleton, a.motion).ok());
    EXPECT_TRUE(ListDir(dir).empty());
    chmod(dir.c_str(), 0700);
    rmdir(dir.c_str());
  }
}

TEST(BvhWriteTest, BadOrderOrMismatchedMotionIsRejected) {
  const BvhFile a = MustRead(kChain);
  BvhWriteOptions options;
  options.euler_order = "XXY";
  const std::string dir = TempDir();
  const Status s = WriteBvhFile(dir + "/out.bvh", a.skeleton, a.motion, options);
  ASSERT_FALSE(s.ok());
  EXPECT_CONTAINS(s.message(), "repeats an axis");
  Motion short_motion = a.motion;
  short_motion.rotations.pop_back();
  EXPECT_FALSE(WriteBvhFile(dir + "/out.bvh", a.skeleton, short_motion).ok());
  EXPECT_TRUE(ListDir(dir).empty());
  rmdir(dir.c_str());
}

// ----------------------------------------------------------------------------------------------
// Cross-check with another tool: three.js's BVHLoader (installed by scripts/prepare-viewer.sh)
// must place every joint of a portable file where anyrig's FK does. It adds position channels
// to OFFSETs, so a Bandai file as read (positions on every joint) must come out wrong there.

// Largest distance, relative to the rig's radius, between three.js's joint positions for
// `bvh_path` and anyrig's for `reference` (every frame). Negative when three.js is missing.
double ThreeJsError(const std::string& bvh_path, const BvhFile& reference, const std::string& dir) {
  const std::string three = std::string(ANYRIG_SOURCE_DIR) + "/third_party/npm/node_modules/three";
  if (std::system("command -v node > /dev/null 2>&1") != 0) return -1;
  if (!std::ifstream(three + "/examples/jsm/loaders/BVHLoader.js")) return -1;
  const WorldMotion w = ForwardKinematics(reference.skeleton, reference.motion);
  std::ofstream json(dir + "/ref.json");
  json.precision(17);
  json << "{\"fps\": " << reference.motion.fps << ", \"frames\": [";
  for (int t = 0; t < w.num_frames; ++t) {
    json << (t ? ",[" : "[");
    for (int j = 0; j < w.num_joints; ++j) {
      const Eigen::Vector3d& p = w.position(t, j);
      json << (j ? ",[" : "[") << p.x() << "," << p.y() << "," << p.z() << "]";
    }
    json << "]";
  }
  json << "]}\n";
  json.close();
  std::ofstream script(dir + "/check.mjs");
  script << "import fs from 'fs';\n"
            "import * as THREE from '"
         << three
         << "/build/three.module.js';\n"
            "import { BVHLoader } from '"
         << three
         << "/examples/jsm/loaders/BVHLoader.js';\n"
            "const ref = JSON.parse(fs.readFileSync(process.argv[3], 'utf8'));\n"
            "const bvh = new BVHLoader().parse(fs.readFileSync(process.argv[2], 'utf8'));\n"
            "const bones = bvh.skeleton.bones.filter(b => b.name !== 'ENDSITE');\n"
            "const group = new THREE.Group(); group.add(bvh.skeleton.bones[0]);\n"
            "const mixer = new THREE.AnimationMixer(group);\n"
            "const action = mixer.clipAction(bvh.clip);\n"
            "action.setLoop(THREE.LoopOnce); action.clampWhenFinished = true; action.play();\n"
            "let worst = 0, radius = 1e-12; const v = new THREE.Vector3();\n"
            "ref.frames.forEach((frame, t) => {\n"
            "  mixer.setTime(t / ref.fps); group.updateMatrixWorld(true);\n"
            "  bones.forEach((b, j) => {\n"
            "    b.getWorldPosition(v); const p = frame[j], r = frame[0];\n"
            "    worst = Math.max(worst, Math.hypot(v.x - p[0], v.y - p[1], v.z - p[2]));\n"
            "    radius = Math.max(radius, Math.hypot(p[0] - r[0], p[1] - r[1], p[2] - r[2]));\n"
            "  });\n"
            "});\n"
            "console.log(bones.length === ref.frames[0].length ? worst / radius : 1e300);\n";
  script.close();
  const std::string out = dir + "/three.txt";
  const std::string cmd =
      "node '" + dir + "/check.mjs' '" + bvh_path + "' '" + dir + "/ref.json' > '" + out + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream result(out);
  double error = 1e300;
  result >> error;
  EXPECT_EQ(rc, 0) << "three.js check failed; output in " << out;
  for (const char* f : {"/ref.json", "/check.mjs", "/three.txt"}) std::remove((dir + f).c_str());
  return error;
}

TEST(BvhThreeJsTest, PortableFilesReadAlikeInThreeJs) {
  const std::string dir = TempDir();
  for (const char* rig : {"human_bandai_walk.bvh", "human_accad_walk.bvh", "fox_walk.bvh"}) {
    Result<BvhFile> a = ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + rig);
    ASSERT_TRUE(a.ok()) << a.status().message();
    BvhWriteOptions portable;
    portable.keep_layout = false;
    const std::string path = dir + "/portable.bvh";
    ASSERT_TRUE(WriteBvhFile(path, a->skeleton, a->motion, portable).ok());
    const double error = ThreeJsError(path, *a, dir);
    if (error < 0) {
      rmdir(dir.c_str());
      GTEST_SKIP() << "node or three.js (scripts/prepare-viewer.sh) not installed";
    }
    EXPECT_LT(error, 1e-5) << rig;
    if (std::string(rig) == "human_bandai_walk.bvh") {
      // The source layout (positions replacing OFFSETs on every joint) is what three.js misreads.
      EXPECT_GT(ThreeJsError(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + rig, *a, dir),
                0.05);
    }
    std::remove(path.c_str());
  }
  rmdir(dir.c_str());
}

// ----------------------------------------------------------------------------------------------
// The real corpus: every clip loads, and keep-layout writing round-trips.

TEST(BvhCorpusTest, EveryManifestClipLoadsAndRoundTrips) {
  const std::string data = std::string(ANYRIG_SHARED_DIR) + "/data";
  auto manifest = ReadManifest(data + "/manifest.jsonl");
  if (!manifest.ok()) GTEST_SKIP() << manifest.status().message();
  const auto start = std::chrono::steady_clock::now();
  std::map<std::string, int> files, warnings;
  std::map<std::string, double> worst;
  int total = 0;
  for (const ManifestEntry& entry : *manifest) {
    const std::string& file = entry.file;
    const std::string& source = entry.source;
    ++total;
    Result<BvhFile> a = ReadBvhFile(data + "/" + file);
    ASSERT_TRUE(a.ok()) << a.status().message();
    ++files[source];
    warnings[source] += static_cast<int>(a->warnings.size());
    Result<BvhFile> b =
        ReadBvhString(WriteBvhString(a->skeleton, a->motion), file + " (rewritten)");
    ASSERT_TRUE(b.ok()) << b.status().message();
    ASSERT_EQ(a->skeleton.names, b->skeleton.names) << file;
    ASSERT_EQ(a->skeleton.channels, b->skeleton.channels) << file;
    ASSERT_EQ(a->motion.num_frames, b->motion.num_frames) << file;
    // Compare every 4th frame (the FK dominates the time).
    auto sample = [](const Motion& m) {
      Motion s;
      s.fps = m.fps;
      s.num_joints = m.num_joints;
      for (int t = 0; t < m.num_frames; t += 4) {
        ++s.num_frames;
        for (int j = 0; j < m.num_joints; ++j) {
          s.rotations.push_back(m.rotation(t, j));
          s.translations.push_back(m.translation(t, j));
        }
      }
      return s;
    };
    const WorldMotion wa = ForwardKinematics(a->skeleton, sample(a->motion));
    const WorldMotion wb = ForwardKinematics(b->skeleton, sample(b->motion));
    // Rig height: vertical extent of frame 0 (joints and End Sites).
    double lo = 1e300, hi = -1e300;
    for (int j = 0; j < wa.num_joints && wa.num_frames > 0; ++j) {
      lo = std::min(lo, wa.position(0, j).y());
      hi = std::max(hi, wa.position(0, j).y());
    }
    for (int e = 0; e < wa.num_end_sites && wa.num_frames > 0; ++e) {
      lo = std::min(lo, wa.end_site(0, e).y());
      hi = std::max(hi, wa.end_site(0, e).y());
    }
    // A flat frame 0 (Quaternius' anglerfish lies on its side) measures by its size instead.
    const double height = std::max(hi - lo, 0.25 * RigSize(wa));
    double err = 0.0;
    for (size_t i = 0; i < wa.positions.size(); ++i)
      err = std::max(err, (wa.positions[i] - wb.positions[i]).norm());
    for (size_t i = 0; i < wa.end_sites.size(); ++i)
      err = std::max(err, (wa.end_sites[i] - wb.end_sites[i]).norm());
    worst[source] = std::max(worst[source], err / height);
    EXPECT_LT(err / height, 1e-4) << file;
    // The stricter bound of the example rigs, relative to the rig size (box diagonal).
    EXPECT_LT(err / RigSize(wa), 1e-6) << file;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("corpus: %d files in %.1f s\n", total, seconds);
  for (const auto& [source, n] : files) {
    std::printf("  %-12s %4d files  %3d warnings  worst round-trip error %.2e of rig height\n",
                source.c_str(), n, warnings[source], worst[source]);
  }
  EXPECT_EQ(total, 1182);
}

}  // namespace
}  // namespace anyrig
