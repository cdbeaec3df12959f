#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "deform/animation_io.h"
#include "deform/bvh.h"
#include "deform/laplacian.h"
#include "deform/markers.h"
#include "deform/trc.h"
#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

std::string SharedData(const std::string& rel) {
  return std::string(MVCAP_SHARED_DATA_DIR) + "/" + rel;
}

fs::path TempDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_deform_io_" + name + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

TEST(Bvh, ReadsCmuFilesAndBuildsRigidBoneTemplate) {
  const std::string path = SharedData("mocap/cmu_131_01_start_walk_stop_max.bvh");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not found: " << path;
  BvhMotion motion;
  std::string error;
  ASSERT_TRUE(ReadBvh(path, &motion, &error)) << error;
  EXPECT_EQ(motion.num_frames(), 994);
  EXPECT_NEAR(motion.frame_time_s, 1.0 / 120, 1e-6);
  BoneTemplateOptions options;
  const Eigen::MatrixX3d joints = BvhJointPositions(motion, 0, options);
  // A standing adult in metres, z up.
  const double height = joints.col(2).maxCoeff() - joints.col(2).minCoeff();
  EXPECT_GT(height, 1.3);
  EXPECT_LT(height, 2.0);
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  std::vector<int> labels;
  std::vector<Eigen::MatrixX3d> frames;
  BoneTemplate(motion, {0, 300, 600}, 0, options, &V, &F, &labels, &frames);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(labels.size(), static_cast<size_t>(V.rows()));
  EXPECT_LT((frames[0] - V).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(IsClosedSurface(F));
  // Each bone is rigid: its edge lengths are kept in every frame.
  EXPECT_LT(MeanEdgeLengthDistortion(V, frames[2], F), 1e-9);
  EXPECT_GT((frames[2] - V).cwiseAbs().maxCoeff(), 0.1);  // the walk moves
  // The default marker set of the 31-joint CMU skeleton stays within the paper's 35-65, spread
  // over the body (farthest-point subset): every marker has another within 0.5 m but none
  // closer than 1 cm.
  std::vector<int> parents;
  for (const BvhMotion::Joint& j : motion.joints) parents.push_back(j.parent);
  const std::vector<int> markers = DefaultTemplateMarkers(V, labels, joints, parents);
  EXPECT_GE(markers.size(), 35u);
  EXPECT_LE(markers.size(), 65u);
  for (int a : markers) {
    double nearest = 1e9;
    for (int b : markers)
      if (a != b) nearest = std::min(nearest, (V.row(a) - V.row(b)).norm());
    EXPECT_GT(nearest, 0.01);
    EXPECT_LT(nearest, 0.5);
  }
}

/// A BVH's bone template at frame 0 with middle rings (BoneTemplateOptions::middle_ring).
struct MidRingBones {
  BvhMotion motion;
  BoneTemplateOptions options;
  Eigen::MatrixX3d V;        ///< template vertices, metres
  std::vector<int> labels;   ///< joint per vertex
  std::vector<int> parents;  ///< per joint
  Eigen::MatrixX3d joints;   ///< joint positions at frame 0
};

bool LoadMidRingBones(const std::string& path, MidRingBones* b, std::string* error) {
  if (!ReadBvh(path, &b->motion, error)) return false;
  b->options.middle_ring = true;
  b->joints = BvhJointPositions(b->motion, 0, b->options);
  Eigen::MatrixX3i F;
  std::vector<Eigen::MatrixX3d> frames;
  BoneTemplate(b->motion, {}, 0, b->options, &b->V, &F, &b->labels, &frames);
  for (const BvhMotion::Joint& j : b->motion.joints) b->parents.push_back(j.parent);
  return true;
}

// Mid-bone rings on the CMU skeleton's bone template: every marker sits on the middle ring of
// a bone at least min_ring_bone_m long (at the prism's radius from the bone's mid-point), or at
// a joint that ends no such bone (hands, feet); none at an elbow, knee, shoulder or hip; and the
// farthest-point subset keeps at least two of the four markers of every long limb bone.
TEST(DefaultTemplateMarkers, MidBoneRingsSitHalfWayAlongTheLongBones) {
  const std::string path = SharedData("mocap/cmu_131_01_start_walk_stop_max.bvh");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not found: " << path;
  MidRingBones bones;
  std::string error;
  ASSERT_TRUE(LoadMidRingBones(path, &bones, &error)) << error;
  const BvhMotion& motion = bones.motion;
  const BoneTemplateOptions& options = bones.options;
  const Eigen::MatrixX3d& V = bones.V;
  const std::vector<int>& labels = bones.labels;
  const std::vector<int>& parents = bones.parents;
  const Eigen::MatrixX3d& joints = bones.joints;
  DefaultMarkerOptions marker_options;
  marker_options.mid_bone_rings = true;
  const std::vector<int> markers =
      DefaultTemplateMarkers(V, labels, joints, parents, marker_options);
  EXPECT_GE(markers.size(), 35u);
  EXPECT_LE(markers.size(), 65u);
  const int J = static_cast<int>(joints.rows());
  auto length = [&](int j) { return (joints.row(j) - joints.row(parents[j])).norm(); };
  std::vector<char> on_long_bone(J, 0);
  for (int j = 0; j < J; ++j)
    if (parents[j] >= 0 && length(j) >= marker_options.min_ring_bone_m)
      on_long_bone[j] = on_long_bone[parents[j]] = 1;
  // Rounding of the bone template's vertices (metres).
  constexpr double kOnRingM = 1e-9;
  std::vector<int> per_bone(J, 0);
  for (int v : markers) {
    int ring_of = -1;
    bool at_short_joint = false;
    for (int j = 0; j < J; ++j) {
      const double r = std::min(options.radius_m, 0.2 * (parents[j] >= 0 ? length(j) : 0.0));
      if (parents[j] == labels[v] && on_long_bone[j] &&
          length(j) >= marker_options.min_ring_bone_m &&
          std::abs((V.row(v) - 0.5 * (joints.row(j) + joints.row(parents[j]))).norm() - r) <
              kOnRingM)
        ring_of = j;
      if (!on_long_bone[j] &&
          (V.row(v) - joints.row(j)).norm() <= options.radius_m + marker_options.ring_tolerance_m)
        at_short_joint = true;
    }
    EXPECT_TRUE(ring_of >= 0 || at_short_joint) << "marker at template vertex " << v;
    if (ring_of >= 0) ++per_bone[ring_of];
  }
  for (const char* name : {"LeftKnee", "LeftAnkle", "RightKnee", "RightAnkle", "LeftElbow",
                           "LeftWrist", "RightElbow", "RightWrist"}) {
    int j = -1;
    for (int k = 0; k < J; ++k)
      if (motion.joints[k].name == name) j = k;
    ASSERT_GE(j, 0) << name;
    EXPECT_GE(per_bone[j], 2) << "bone ending at " << name;
  }
}

// Unmarked joints (a registered BVH's thumbs and wrists, RegisteredBvh::off_hand_chain) get no
// marker on their bones, with either layout; the hand's chain to its longest finger keeps its
// markers, and a joint whose ring holds only unmarked vertices adds none from elsewhere.
TEST(DefaultTemplateMarkers, UnmarkedJointsGetNoMarkers) {
  const std::string path = SharedData("mocap/cmu_01_01_hop_fairmotion.bvh");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not found: " << path;
  MidRingBones bones;
  std::string error;
  ASSERT_TRUE(LoadMidRingBones(path, &bones, &error)) << error;
  const BvhMotion& motion = bones.motion;
  const Eigen::MatrixX3d& V = bones.V;
  const std::vector<int>& labels = bones.labels;
  const std::vector<int>& parents = bones.parents;
  const Eigen::MatrixX3d& joints = bones.joints;
  auto index = [&](const std::string& name) {
    for (size_t k = 0; k < motion.joints.size(); ++k)
      if (motion.joints[k].name == name) return static_cast<int>(k);
    return -1;
  };
  const int J = static_cast<int>(joints.rows());
  std::vector<char> unmarked(J, 0);
  for (const char* name : {"LeftHand", "LThumb", "RightHand", "RThumb"}) {
    ASSERT_GE(index(name), 0) << name;
    unmarked[index(name)] = 1;
  }
  for (bool rings : {false, true}) {
    DefaultMarkerOptions marker_options;
    marker_options.mid_bone_rings = rings;
    marker_options.unmarked_joints = unmarked;
    const std::vector<int> markers =
        DefaultTemplateMarkers(V, labels, joints, parents, marker_options);
    EXPECT_GE(markers.size(), 35u);
    int on_fingers = 0;
    for (int v : markers) {
      EXPECT_FALSE(unmarked[labels[v]]) << "marker on joint " << motion.joints[labels[v]].name;
      on_fingers += labels[v] == index("LeftFingerBase") || labels[v] == index("LFingers");
    }
    EXPECT_GE(on_fingers, 1) << (rings ? "mid-bone rings" : "joint rings");
  }
  DefaultMarkerOptions wrong;
  wrong.unmarked_joints.assign(J + 1, 0);
  EXPECT_THROW(DefaultTemplateMarkers(V, labels, joints, parents, wrong), std::invalid_argument);
}

// A bone off the limb's centre (as a spine lies near the back): a marker 2 cm in front of the
// bone is nearer the limb's back than its front, so the closest vertex is on the back; the ray
// from the bone through the marker finds the front.
TEST(ProposeScanPartnersAlongRays, FindsTheSkinTheMarkerFaces) {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  constexpr double kRadius = 0.05;
  testing::MakeCylinder(0.4, kRadius, 9, 24, &V, &F);  // along x, centre line y = z = 0
  const std::vector<int> scan_labels(V.rows(), 0), parents = {-1};
  const Eigen::RowVector3d origin(0.2, -0.025, 0.0);  // the bone, 2.5 cm behind the centre
  Eigen::MatrixX3d point(1, 3), origins(1, 3);
  point.row(0) = origin + Eigen::RowVector3d(0, 0.02, 0);  // 2 cm in front of the bone
  origins.row(0) = origin;
  const int closest = ProposeScanPartnersBySegment(point, {0}, V, scan_labels, parents)[0];
  const int along = ProposeScanPartnersAlongRays(point, origins, {0}, V, scan_labels, parents)[0];
  EXPECT_LT(V(closest, 1), 0.0);  // the back
  // The front vertex of the middle ring, on the ray.
  EXPECT_NEAR(V(along, 1), kRadius, 1e-9);
  EXPECT_NEAR(V(along, 0), 0.2, 1e-9);
}

TEST(Bvh, ReportsSyntaxErrorsWithLine) {
  const fs::path dir = TempDir("bvh");
  const std::string path = (dir / "bad.bvh").string();
  std::ofstream(path) << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n}\n";
  BvhMotion motion;
  std::string error;
  EXPECT_FALSE(ReadBvh(path, &motion, &error));
  EXPECT_NE(error.find("bad.bvh:"), std::string::npos) << error;
  std::ofstream(path) << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition "
                         "Zposition\n End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\n"
                         "Frame Time: 0.01\n1 2 3\n4 5\n";
  EXPECT_FALSE(ReadBvh(path, &motion, &error));
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  fs::remove_all(dir);
}

TEST(Trc, TruncatedFileIsAnErrorOrAReportedPartialRead) {
  const std::string path = SharedData("markers/markers.trc");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data not found: " << path;
  TrcData data;
  std::string warning, error;
  EXPECT_FALSE(ReadTrc(path, {}, &data, &warning, &error));
  EXPECT_NE(error.find("652"), std::string::npos) << error;
  EXPECT_NE(error.find("93"), std::string::npos) << error;
  TrcReadOptions options;
  options.allow_truncated = true;
  ASSERT_TRUE(ReadTrc(path, options, &data, &warning, &error)) << error;
  EXPECT_TRUE(data.truncated);
  EXPECT_NE(warning.find("truncated"), std::string::npos);
  EXPECT_EQ(data.num_frames(), 93);
  ASSERT_EQ(data.marker_names.size(), 51u);
  EXPECT_EQ(data.marker_names[0], "ASISl");
  EXPECT_NEAR(data.positions[0](0, 0), 0.7337041, 1e-9);
  EXPECT_DOUBLE_EQ(data.data_rate_hz, 100.0);
  // The data set's reference (pyomeca): a 4 x 51 x 93 homogeneous array with mean 319.80344 mm,
  // i.e. x, y, z plus a row of ones.
  double sum = 0;
  int count = 0;
  for (const auto& P : data.positions)
    for (Eigen::Index i = 0; i < P.size(); ++i)
      if (std::isfinite(P.data()[i])) sum += 1e3 * P.data()[i], ++count;
  ASSERT_EQ(count, 3 * 51 * 93);
  EXPECT_NEAR((sum + count / 3.0) / (4.0 * 51 * 93), 319.803440918195, 1e-6);
}

TEST(Markers, JsonRoundTripAndValidation) {
  const fs::path dir = TempDir("markers");
  const std::string path = (dir / "markers.json").string();
  std::vector<MarkerPair> markers = {{1, 10, 1.0}, {2, 20, 0.5}, {3, 30, 1.0}, {4, 40, 2.0}};
  std::string error;
  ASSERT_TRUE(WriteMarkers(path, markers, &error)) << error;
  std::vector<MarkerPair> back;
  ASSERT_TRUE(ReadMarkers(path, &back, &error)) << error;
  ASSERT_EQ(back.size(), 4u);
  EXPECT_EQ(back[1].scan_vertex, 20);
  EXPECT_DOUBLE_EQ(back[1].weight, 0.5);
  EXPECT_TRUE(ValidateMarkers(back, 5, 41, &error)) << error;
  EXPECT_FALSE(ValidateMarkers(back, 5, 40, &error));
  EXPECT_NE(error.find("scan vertex 40 does not exist"), std::string::npos) << error;
  back[2].scan_vertex = 10;
  EXPECT_FALSE(ValidateMarkers(back, 5, 41, &error));
  EXPECT_NE(error.find("duplicate scan vertex 10"), std::string::npos) << error;
  back.resize(3);
  EXPECT_FALSE(ValidateMarkers(back, 5, 41, &error));
  std::ofstream(path) << "{\"markers\": [{\"template\": 1}]}";
  EXPECT_FALSE(ReadMarkers(path, &back, &error));
  EXPECT_NE(error.find("marker 0"), std::string::npos) << error;
  fs::remove_all(dir);
}

TEST(AnimationIo, Pc2AndGlbRoundTrip) {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  testing::MakeIcosphere(0.5, 2, &V, &F);
  std::mt19937 rng(5);
  std::normal_distribution<double> normal(0.0, 0.01);
  std::vector<Eigen::MatrixX3d> frames(4, V);
  for (auto& f : frames)
    for (Eigen::Index i = 0; i < f.size(); ++i) f.data()[i] += normal(rng);
  const fs::path dir = TempDir("anim");
  std::string error;
  ASSERT_TRUE(WritePc2((dir / "a.pc2").string(), frames, 10, 1, &error)) << error;
  std::vector<Eigen::MatrixX3d> back;
  double start, rate;
  ASSERT_TRUE(ReadPc2((dir / "a.pc2").string(), &back, &start, &rate, &error)) << error;
  ASSERT_EQ(back.size(), 4u);
  // float32 storage of coordinates below 1 m.
  constexpr double kFloatTolerance = 1e-6;
  for (int i = 0; i < 4; ++i)
    EXPECT_LT((back[i] - frames[i]).cwiseAbs().maxCoeff(), kFloatTolerance);
  EXPECT_EQ(start, 10);
  ASSERT_TRUE(WriteGlbMorphAnimation((dir / "a.glb").string(), V, F, frames,
                                     {0.4, 0.44, 0.48, 0.52}, {10, 11, 12, 13}, 25.0, &error))
      << error;
  Eigen::MatrixX3d V_back;
  Eigen::MatrixX3i F_back;
  ASSERT_TRUE(ReadGlbMorphFrames((dir / "a.glb").string(), &V_back, &F_back, &back, &error))
      << error;
  EXPECT_LT((V_back - V).cwiseAbs().maxCoeff(), kFloatTolerance);
  EXPECT_EQ(F_back, F);
  ASSERT_EQ(back.size(), 4u);
  for (int i = 0; i < 4; ++i)
    EXPECT_LT((back[i] - frames[i]).cwiseAbs().maxCoeff(), 2 * kFloatTolerance);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
