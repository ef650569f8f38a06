// Character files through assimp (skeleton/scene_file.h): the shared CC0 characters read into
// the same Skeleton and Motion as their BVH exports, and bad files are clear errors.
#include "skeleton/scene_file.h"
#include "skeleton/glb_writer.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <Eigen/Geometry>

#include "skeleton/kinematics.h"

namespace anyrig {
namespace {

const std::string kData = std::string(ANYRIG_SOURCE_DIR) + "/../shared/data/";

bool HaveData() { return std::filesystem::exists(kData + "characters/Fox.glb"); }

// The largest distance, after the best similarity transform (scale, rotation, shift) over all
// frames, between the joints the two clips share by name ('.' read as '_'), in units of the
// BVH clip's height.
double AlignedError(const BvhFile& scene, const BvhFile& bvh, int* shared) {
  const WorldMotion a = ForwardKinematics(scene.skeleton, scene.motion);
  const WorldMotion b = ForwardKinematics(bvh.skeleton, bvh.motion);
  std::vector<std::pair<int, int>> common;
  for (int j = 0; j < scene.skeleton.num_joints(); ++j) {
    std::string n = scene.skeleton.names[j];
    for (char& c : n) c = c == '.' ? '_' : c;
    const int k = bvh.skeleton.Find(n);
    if (k >= 0) common.push_back({j, k});
  }
  *shared = static_cast<int>(common.size());
  const int T = std::min(a.num_frames, b.num_frames);
  Eigen::MatrixXd X(3, T * common.size()), Y(3, T * common.size());
  int c = 0;
  for (int t = 0; t < T; ++t) {
    for (const auto& [j, k] : common) X.col(c) = a.position(t, j), Y.col(c) = b.position(t, k), ++c;
  }
  const Eigen::Matrix4d u = Eigen::umeyama(X, Y, true);
  double height = 0, worst = 0;
  for (int i = 0; i < Y.cols(); ++i) height = std::max(height, (Y.col(i) - Y.col(0)).norm());
  for (int i = 0; i < X.cols(); ++i) {
    worst = std::max(worst, ((u * X.col(i).homogeneous()).head<3>() - Y.col(i)).norm());
  }
  return worst / height;
}

TEST(SceneFileTest, TheSharedCharactersAgreeWithTheirBvhExports) {
  if (!HaveData()) GTEST_SKIP() << "no ../shared/data";
  const struct {
    const char* file;
    const char* clip;
    const char* bvh;
    int clips;
  } cases[] = {
      {"characters/Fox.glb", "Walk", "quaternius/Fox__Walk.bvh", 12},
      {"characters/KnightCharacter.glb", "Walking", "quaternius/KnightCharacter__Walking.bvh", 12},
      {"characters/Cat.fbx", "Walking", "quaternius-extra/Cat__Walking.bvh", 2},
      {"characters/Trex.fbx", "TRex_Walk", "quaternius/Trex__TRex_Walk.bvh", 6},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    auto scene = ReadSceneFile(kData + c.file);
    ASSERT_TRUE(scene.ok()) << scene.status().message();
    EXPECT_EQ(static_cast<int>(scene->clips.size()), c.clips);
    EXPECT_GT(scene->skinned_meshes, 0);
    EXPECT_TRUE(scene->cm_per_unit.has_value());
    std::string chosen;
    auto clip = ReadMotionFile(kData + c.file, c.clip, &chosen);
    ASSERT_TRUE(clip.ok()) << clip.status().message();
    EXPECT_NE(chosen.find(std::string("clip '") + c.clip + "'"), std::string::npos) << chosen;
    auto bvh = ReadBvhFile(kData + c.bvh);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    EXPECT_EQ(clip->motion.num_frames, bvh->motion.num_frames);
    EXPECT_NEAR(clip->motion.fps, bvh->motion.fps, 1e-3);
    int shared = 0;
    EXPECT_LT(AlignedError(*clip, *bvh, &shared), 1e-3);
    EXPECT_EQ(shared, bvh->skeleton.num_joints());  // every joint of the export is there
  }
}

TEST(SceneFileTest, TheFirstClipByDefaultAndAnUnknownClipNamesTheClips) {
  if (!HaveData()) GTEST_SKIP() << "no ../shared/data";
  std::string chosen;
  auto first = ReadMotionFile(kData + "characters/Fox.glb", "", &chosen);
  ASSERT_TRUE(first.ok()) << first.status().message();
  EXPECT_NE(chosen.find("clip 'Attack'"), std::string::npos) << chosen;
  auto prefixed = ReadMotionFile(kData + "characters/Fox.glb", "AnimalArmature|Gallop");
  ASSERT_TRUE(prefixed.ok()) << prefixed.status().message();
  auto missing = ReadMotionFile(kData + "characters/Fox.glb", "Moonwalk");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no clip named 'Moonwalk' (clips: Attack, Death"),
            std::string::npos)
      << missing.status().message();
  // A BVH path reads as BVH; a clip name there is an error.
  auto bvh = ReadMotionFile(kData + "quaternius/Fox__Walk.bvh");
  ASSERT_TRUE(bvh.ok()) << bvh.status().message();
  EXPECT_FALSE(ReadMotionFile(kData + "quaternius/Fox__Walk.bvh", "Walk").ok());
}

std::string Temp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("anyrig_scene_" + name)).string();
}

// glb -> Skeleton/Motion -> glb: the written copy has one clip more, the same meshes, skins and
// materials, its other clips as they were, and the new clip gives every joint's world position
// back within 1e-5 of the height.
TEST(GlbWriterTest, AClipWrittenBackReadsTheSameAndTheRestIsKept) {
  if (!HaveData()) GTEST_SKIP() << "no ../shared/data";
  const std::string in = kData + "characters/Fox.glb", out = Temp("fox_written.glb");
  auto clip = ReadMotionFile(in, "Walk");
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  auto tracks = SceneNodeTracks(in, clip->motion);
  ASSERT_TRUE(tracks.ok()) << tracks.status().message();
  ASSERT_TRUE(WriteGlbWithAnimation(in, out, "a fox walks", *tracks, clip->motion.fps).ok());
  auto before = ReadSceneFile(in), after = ReadSceneFile(out);
  ASSERT_TRUE(before.ok() && after.ok());
  EXPECT_EQ(after->meshes, before->meshes);
  EXPECT_EQ(after->skinned_meshes, before->skinned_meshes);
  EXPECT_EQ(after->materials, before->materials);
  ASSERT_EQ(after->clips.size(), before->clips.size() + 1);
  EXPECT_EQ(after->clips.back().name, "a fox walks");
  const auto world_error = [](const BvhFile& a, const BvhFile& b) {
    const WorldMotion wa = ForwardKinematics(a.skeleton, a.motion), wb = ForwardKinematics(b.skeleton, b.motion);
    EXPECT_EQ(wa.positions.size(), wb.positions.size());
    double worst = 0, height = 0;
    for (size_t i = 0; i < std::min(wa.positions.size(), wb.positions.size()); ++i) {
      worst = std::max(worst, (wa.positions[i] - wb.positions[i]).norm());
      height = std::max(height, (wa.positions[i] - wa.positions[0]).norm());
    }
    return worst / height;
  };
  auto back = ReadMotionFile(out, "a fox walks");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->motion.num_frames, clip->motion.num_frames);
  EXPECT_LT(world_error(*clip, *back), 1e-5);
  auto gallop = ReadMotionFile(in, "Gallop"), kept = ReadMotionFile(out, "Gallop");
  ASSERT_TRUE(gallop.ok() && kept.ok());
  EXPECT_LT(world_error(*gallop, *kept), 1e-9);
  // The same name twice, a BVH as input, a motion of another rig: errors, nothing written.
  const std::string again = Temp("fox_again.glb");
  Status twice = WriteGlbWithAnimation(out, again, "a fox walks", *tracks, 24);
  EXPECT_NE(twice.message().find("already has an animation named 'a fox walks'"), std::string::npos) << twice.message();
  Status bvh = WriteGlbWithAnimation(kData + "quaternius/Fox__Walk.bvh", again, "x", *tracks, 24);
  EXPECT_NE(bvh.message().find("not a binary glTF"), std::string::npos) << bvh.message();
  EXPECT_FALSE(SceneNodeTracks(kData + "characters/KnightCharacter.glb", clip->motion).ok());
  EXPECT_FALSE(std::filesystem::exists(again));
  std::remove(out.c_str());
}


TEST(SceneFileTest, BadFilesAreClearErrorsNamingTheFile) {
  if (!HaveData()) GTEST_SKIP() << "no ../shared/data";
  std::ifstream in(kData + "characters/Fox.glb", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // a minimal glTF with one triangle and no skin: a mesh without an armature
  const std::string mesh_only = R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0,
    "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    "buffers": [{"byteLength": 36, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}],
    "bufferViews": [{"buffer": 0, "byteLength": 36}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                   "min": [0, 0, 0], "max": [1, 1, 0]}]})";
  const struct {
    std::string name, content, message;
  } cases[] = {
      {"truncated.glb", bytes.substr(0, bytes.size() / 2), "cannot read"},
      {"corrupt.glb", std::string(4096, '\x5a'), "cannot read"},
      {"empty.fbx", "", "empty file"},
      {"mesh_only.gltf", mesh_only, "no armature"},
  };
  for (const auto& c : cases) {
    const std::string path = Temp(c.name);
    std::ofstream(path, std::ios::binary) << c.content;
    auto read = ReadMotionFile(path);
    ASSERT_FALSE(read.ok()) << c.name;
    EXPECT_NE(read.status().message().find(path), std::string::npos) << read.status().message();
    EXPECT_NE(read.status().message().find(c.message), std::string::npos) << read.status().message();
    std::remove(path.c_str());
  }
  EXPECT_FALSE(ReadSceneFile(Temp("missing.glb")).ok());
  EXPECT_TRUE(IsSceneFile("a/B.GLB"));
  EXPECT_FALSE(IsSceneFile("a.bvh"));
}

}  // namespace
}  // namespace anyrig
