// glTF 2.0 skinned templates: the studio template written as a skinned .glb reads back with the
// same vertices, joints and weights and poses the same under SkinVertices; Mixamo/Rigify-style
// bone names map to the standard joints with unmapped bones folded into their ancestors; bad
// files fail with one line naming the file; and (slow) a rig re-exported by Blender 3.4 reads.

#include "tracking/gltf_template.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>

#include "studio/body_generator.h"
#include "tests/support/sequenced_draws.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

// The .glb stores positions and weights as 32-bit floats: a coordinate of at most 2 m rounds by
// at most 2 * 2^-24 m = 1.2e-7 m, a weight by 6e-8. Posing multiplies position rounding by at
// most 1 (rotations) and weight rounding by the distance a vertex travels (< 4 m), so
// 4 * 6e-8 * 4 + 1.2e-7 < 1.2e-6 m; we allow 2e-6 m.
constexpr double kFloatPositionTolerance = 2e-6;  // m
constexpr double kFloatWeightTolerance = 1e-6;

fs::path TempDir(const std::string& tag) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_gltf_" + tag + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

const SkinnedMesh& Template() {
  static const SkinnedMesh body = GenerateBody(BodyParams::Template());
  return body;
}

// A seeded pose: every joint rotated by up to 35 degrees about a random axis, root moved.
Pose RandomPose(int num_joints, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Pose pose = Pose::Rest(num_joints);
  pose.root_translation =
      DrawVector<3>([&] { return u(rng); }).cwiseProduct(Eigen::Vector3d(1, 1, 0.1));
  for (auto& q : pose.local_rotations) {
    const Eigen::Vector3d axis = DrawVector<3>([&] { return u(rng); }).normalized();
    q = Eigen::Quaterniond(Eigen::AngleAxisd(35.0 * M_PI / 180.0 * u(rng), axis));
  }
  return pose;
}

// Dense #V x 19 weights of a skinned mesh.
Eigen::MatrixXd DenseWeights(const SkinnedMesh& s) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(s.num_vertices(), s.skeleton.num_joints());
  for (int v = 0; v < s.num_vertices(); ++v)
    for (int k = 0; k < kMaxSkinInfluences; ++k)
      if (s.weight_joints(v, k) >= 0) w(v, s.weight_joints(v, k)) += s.weights(v, k);
  return w;
}

void ExpectSameTemplate(const SkinnedMesh& a, const SkinnedMesh& b) {
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.mesh.F.rows(), b.mesh.F.rows());
  EXPECT_TRUE((a.mesh.F.array() == b.mesh.F.array()).all());
  EXPECT_LT((a.mesh.V - b.mesh.V).cwiseAbs().maxCoeff(), kFloatPositionTolerance);
  ASSERT_EQ(b.skeleton.names.size(), static_cast<size_t>(kNumStandardJoints));
  for (int j = 0; j < kNumStandardJoints; ++j) {
    EXPECT_EQ(b.skeleton.names[j], StandardJointName(j));
    EXPECT_EQ(b.skeleton.parents[j], StandardJointParent(j));
  }
  EXPECT_LT((a.skeleton.RestPositions() - b.skeleton.RestPositions()).cwiseAbs().maxCoeff(),
            kFloatPositionTolerance);
  EXPECT_LT((DenseWeights(a) - DenseWeights(b)).cwiseAbs().maxCoeff(), kFloatWeightTolerance);
  // Labels are the dominant weight.
  const Eigen::MatrixXd wa = DenseWeights(a);
  int differing = 0;
  for (int v = 0; v < a.num_vertices(); ++v) {
    Eigen::Index best;
    const double top = wa.row(v).maxCoeff(&best);
    if (b.labels[v] != best && wa(v, b.labels[v]) < top - kFloatWeightTolerance) ++differing;
  }
  EXPECT_EQ(differing, 0);
  for (uint64_t seed : {1u, 2u, 3u}) {
    const Pose pose = RandomPose(kNumStandardJoints, seed);
    const Eigen::MatrixX3d pa = SkinVertices(a, pose), pb = SkinVertices(b, pose);
    EXPECT_LT((pa - pb).rowwise().norm().maxCoeff(), kFloatPositionTolerance) << "seed " << seed;
  }
}

TEST(GltfTemplate, StudioTemplateRoundTrips) {
  const fs::path dir = TempDir("roundtrip");
  const std::string path = (dir / "body.glb").string();
  std::string error;
  ASSERT_TRUE(WriteGltfTemplate(path, Template(), &error)) << error;
  SkinnedMesh read;
  GltfTemplateReport report;
  ASSERT_TRUE(ReadGltfTemplate(path, GltfTemplateOptions{}, &read, &error, &report)) << error;
  EXPECT_EQ(report.unmapped_bones, 0);
  EXPECT_EQ(report.vertices, Template().num_vertices()) << report.BriefReport();
  ExpectSameTemplate(Template(), read);
  // The right way up and facing: head above the ankles, the performer's left on -x.
  const Eigen::MatrixX3d joints = read.skeleton.RestPositions();
  EXPECT_GT(joints(4, 2), joints(13, 2) + 1.0);
  EXPECT_LT(joints(static_cast<int>(StandardJoint::kLeftWrist), 0), 0.0);
  fs::remove_all(dir);
}

TEST(GltfTemplate, WrittenFileIsYUpFacingMinusZ) {
  // Read the raw glTF: the head is up (+y) and the left wrist on -x, the performer facing -z:
  // mvcap's world through GltfFromWorld, as Blender's exporter writes a z-up scene, so Blender's
  // importer puts the template back facing +y (docs/conventions.md, "glTF axes").
  const fs::path dir = TempDir("axes");
  const std::string path = (dir / "body.glb").string();
  std::string error;
  ASSERT_TRUE(WriteGltfTemplate(path, Template(), &error)) << error;
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, path)) << err;
  // Joint nodes hold translations only: sum them down the chain.
  std::vector<int> parent(model.nodes.size(), -1);
  for (size_t n = 0; n < model.nodes.size(); ++n)
    for (int c : model.nodes[n].children) parent[c] = static_cast<int>(n);
  auto world = [&](const std::string& name) {
    for (size_t n = 0; n < model.nodes.size(); ++n)
      if (model.nodes[n].name == name) {
        Eigen::Vector3d p = Eigen::Vector3d::Zero();
        for (int k = static_cast<int>(n); k >= 0; k = parent[k])
          p += Eigen::Vector3d(model.nodes[k].translation[0], model.nodes[k].translation[1],
                               model.nodes[k].translation[2]);
        return p;
      }
    ADD_FAILURE() << "no node " << name;
    return Eigen::Vector3d(Eigen::Vector3d::Zero());
  };
  EXPECT_GT(world("head").y(), world("left_ankle").y() + 1.0);
  EXPECT_LT(world("left_wrist").x(), -0.1);
  EXPECT_GT(world("right_wrist").x(), 0.1);
  // In front of the pelvis is -z: the toes (which point forward) have a smaller z than the ankle.
  EXPECT_LT(world("left_toe").z(), world("left_ankle").z() - 0.05);
  fs::remove_all(dir);
}

TEST(GltfTemplate, RigFacingGltfFrontIsTurnedToFacePlusY) {
  // A rig facing glTF's own front (+z), as Mixamo files and glTF-spec assets do: the studio
  // template turned half a turn about z before writing (GltfFromWorld then puts its front on
  // +z). The reader turns it back, so it reads as the template itself, facing +y.
  const fs::path dir = TempDir("facing");
  const std::string path = (dir / "front_plus_z.glb").string();
  const Eigen::Matrix3d half_turn =
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  SkinnedMesh turned = Template();
  turned.mesh.V = turned.mesh.V * half_turn.transpose();
  turned.skeleton =
      MakeStandardSkeleton(Template().skeleton.RestPositions() * half_turn.transpose());
  std::string error;
  ASSERT_TRUE(WriteGltfTemplate(path, turned, &error)) << error;
  SkinnedMesh read;
  ASSERT_TRUE(ReadGltfTemplate(path, GltfTemplateOptions{}, &read, &error)) << error;
  ExpectSameTemplate(Template(), read);
  EXPECT_LT(read.skeleton.RestPositions()(static_cast<int>(StandardJoint::kLeftWrist), 0), 0.0);
  fs::remove_all(dir);
}

TEST(GltfTemplate, MapsCommonRigNames) {
  struct Case {
    const char* name;
    bool rigify;
    const char* joint;  // "" for unmapped
  };
  const Case cases[] = {
      {"mixamorig:Hips", false, "pelvis"},
      {"mixamorig:Spine", false, "spine"},
      {"mixamorig:Spine2", false, "chest"},
      {"mixamorig:LeftArm", false, "left_shoulder"},
      {"mixamorig:LeftForeArm", false, "left_elbow"},
      {"mixamorig:RightHand", false, "right_wrist"},
      {"mixamorig:LeftUpLeg", false, "left_hip"},
      {"mixamorig:RightLeg", false, "right_knee"},
      {"mixamorig:LeftFoot", false, "left_ankle"},
      {"mixamorig:RightToeBase", false, "right_toe"},
      {"mixamorig:LeftHandIndex1", false, ""},
      {"upper_arm.L", false, "left_shoulder"},
      {"DEF-forearm.R", false, "right_elbow"},
      {"thigh.R", false, "right_hip"},
      {"shin.L", false, "left_knee"},
      {"upper_arm.L.001", false, ""},
      {"spine", true, "pelvis"},
      {"spine.001", true, "spine"},
      {"spine.004", true, "neck"},
      {"spine.006", true, "head"},
      {"LeftUpperArm", false, "left_shoulder"},
      {"L_Calf", false, "left_knee"},
      {"lowerleg_r", false, "right_knee"},
      {"Neck", false, "neck"},
      {"left_elbow", false, "left_elbow"},
      {"right_toe", false, "right_toe"},
      {"pelvis", false, "pelvis"},
      {"Armature", false, ""},
  };
  for (const Case& c : cases) {
    const int j = StandardJointForBoneName(c.name, c.rigify);
    EXPECT_EQ(j < 0 ? std::string() : StandardJointName(j), std::string(c.joint)) << c.name;
  }
  // The Mixamo clavicle "LeftShoulder" is a lower-priority candidate than "LeftArm".
  int p_arm = -1, p_clavicle = -1;
  EXPECT_EQ(StandardJointForBoneName("mixamorig:LeftArm", false, &p_arm), 5);
  EXPECT_EQ(StandardJointForBoneName("mixamorig:LeftShoulder", false, &p_clavicle), 5);
  EXPECT_LT(p_arm, p_clavicle);
}

// The template as a Mixamo-style rig: standard joints renamed, an extra Spine1 between Spine and
// Spine2 and a clavicle LeftShoulder between Spine2 and LeftArm, each carrying part of its
// parent's weights, plus an unweighted finger bone. Folding must give the template back.
SkinnedMesh MixamoStyle(const SkinnedMesh& body) {
  const char* mixamo[kNumStandardJoints] = {
      "mixamorig:Hips",         "mixamorig:Spine",     "mixamorig:Spine2",
      "mixamorig:Neck",         "mixamorig:Head",      "mixamorig:LeftArm",
      "mixamorig:LeftForeArm",  "mixamorig:LeftHand",  "mixamorig:RightArm",
      "mixamorig:RightForeArm", "mixamorig:RightHand", "mixamorig:LeftUpLeg",
      "mixamorig:LeftLeg",      "mixamorig:LeftFoot",  "mixamorig:LeftToeBase",
      "mixamorig:RightUpLeg",   "mixamorig:RightLeg",  "mixamorig:RightFoot",
      "mixamorig:RightToeBase"};
  const Eigen::MatrixX3d rest = body.skeleton.RestPositions();
  // New order: standard joints, then Spine1 (19), LeftShoulder (20), LeftHandIndex1 (21).
  Skeleton s;
  for (int j = 0; j < kNumStandardJoints; ++j) {
    s.names.push_back(mixamo[j]);
    s.parents.push_back(body.skeleton.parents[j]);
  }
  // Insertion needs parents before children: rebuild the order explicitly.
  std::vector<Eigen::Vector3d> pos;
  for (int j = 0; j < kNumStandardJoints; ++j) pos.push_back(rest.row(j).transpose());
  const int kSpine = 1, kChest = 2, kLShoulder = 5, kLWrist = 7;
  const Eigen::Vector3d spine1 = 0.5 * (pos[kSpine] + pos[kChest]);
  const Eigen::Vector3d clavicle = 0.5 * (pos[kChest] + pos[kLShoulder]);
  // Order: 0 Hips, 1 Spine, 2 Spine1, 3 Spine2, then the rest with LeftShoulder before LeftArm.
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<Eigen::Vector3d> world;
  std::vector<int> new_index(kNumStandardJoints, -1);
  auto add = [&](const std::string& n, int parent, const Eigen::Vector3d& p) {
    names.push_back(n);
    parents.push_back(parent);
    world.push_back(p);
    return static_cast<int>(names.size()) - 1;
  };
  new_index[0] = add(mixamo[0], -1, pos[0]);
  new_index[kSpine] = add(mixamo[kSpine], new_index[0], pos[kSpine]);
  const int spine1_index = add("mixamorig:Spine1", new_index[kSpine], spine1);
  new_index[kChest] = add(mixamo[kChest], spine1_index, pos[kChest]);
  int clavicle_index = -1;
  for (int j = 3; j < kNumStandardJoints; ++j) {
    int parent = new_index[body.skeleton.parents[j]];
    if (j == kLShoulder) {
      clavicle_index = add("mixamorig:LeftShoulder", new_index[kChest], clavicle);
      parent = clavicle_index;
    }
    new_index[j] = add(mixamo[j], parent, pos[j]);
  }
  const int finger = add("mixamorig:LeftHandIndex1", new_index[kLWrist],
                         pos[kLWrist] + Eigen::Vector3d(-0.05, 0, 0));
  (void)finger;
  s.names = names;
  s.parents = parents;
  s.rest_offsets.clear();
  for (size_t j = 0; j < names.size(); ++j)
    s.rest_offsets.push_back(parents[j] < 0 ? world[j]
                                            : Eigen::Vector3d(world[j] - world[parents[j]]));
  SkinnedMesh out = body;
  out.skeleton = s;
  for (int v = 0; v < out.num_vertices(); ++v) {
    out.labels[v] = new_index[body.labels[v]];
    for (int k = 0; k < kMaxSkinInfluences; ++k)
      if (body.weight_joints(v, k) >= 0)
        out.weight_joints(v, k) = new_index[body.weight_joints(v, k)];
    // Split the spine's and the chest's weight with the extra bones where a slot is free.
    for (int k = 0; k < kMaxSkinInfluences; ++k) {
      const int j = body.weight_joints(v, k);
      if (j != kSpine && j != kChest) continue;
      for (int f = 0; f < kMaxSkinInfluences; ++f)
        if (out.weight_joints(v, f) < 0) {
          out.weight_joints(v, f) = j == kSpine ? spine1_index : clavicle_index;
          out.weights(v, f) = 0.5 * out.weights(v, k);
          out.weights(v, k) *= 0.5;
          break;
        }
    }
  }
  out.Check();
  return out;
}

TEST(GltfTemplate, MixamoRigFoldsUnmappedBones) {
  const fs::path dir = TempDir("mixamo");
  const std::string path = (dir / "mixamo.glb").string();
  const SkinnedMesh rig = MixamoStyle(Template());
  std::string error;
  ASSERT_TRUE(WriteGltfTemplate(path, rig, &error)) << error;
  SkinnedMesh read;
  GltfTemplateReport report;
  ASSERT_TRUE(ReadGltfTemplate(path, GltfTemplateOptions{}, &read, &error, &report)) << error;
  EXPECT_EQ(report.unmapped_bones, 3) << report.BriefReport();
  for (size_t b = 0; b < report.bone_names.size(); ++b) {
    const std::map<std::string, std::string> expected = {
        {"mixamorig:LeftShoulder", "(folded into chest)"},
        {"mixamorig:Spine1", "(folded into spine)"},
        {"mixamorig:LeftHandIndex1", "(folded into left_wrist)"},
        {"mixamorig:LeftArm", "left_shoulder"},
        {"mixamorig:Spine2", "chest"}};
    const auto it = expected.find(report.bone_names[b]);
    if (it != expected.end()) {
      EXPECT_EQ(report.mapped_to[b], it->second) << it->first;
    }
  }
  ExpectSameTemplate(Template(), read);
  fs::remove_all(dir);
}

// A minimal glTF: one triangle, optionally skinned by `bones` joints named as given.
bool WriteTinyGltf(const std::string& path, bool with_skin, const std::vector<std::string>& bones) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  tinygltf::Buffer buf;
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t joints[12] = {0};
  const float weights[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  auto push = [&](const void* p, size_t n) {
    const size_t off = buf.data.size();
    buf.data.insert(buf.data.end(), static_cast<const unsigned char*>(p),
                    static_cast<const unsigned char*>(p) + n);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = off;
    v.byteLength = n;
    m.bufferViews.push_back(v);
    return static_cast<int>(m.bufferViews.size()) - 1;
  };
  auto acc = [&](int view, int ctype, int type) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = ctype;
    a.type = type;
    a.count = 3;
    m.accessors.push_back(a);
    return static_cast<int>(m.accessors.size()) - 1;
  };
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] =
      acc(push(pos, sizeof pos), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
  if (with_skin) {
    prim.attributes["JOINTS_0"] = acc(push(joints, sizeof joints),
                                      TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4);
    prim.attributes["WEIGHTS_0"] =
        acc(push(weights, sizeof weights), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4);
  }
  m.buffers.push_back(buf);
  tinygltf::Mesh mesh;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  if (with_skin) {
    node.skin = 0;
    tinygltf::Skin skin;
    for (size_t b = 0; b < bones.size(); ++b) {
      tinygltf::Node joint;
      joint.name = bones[b];
      if (b + 1 < bones.size()) joint.children.push_back(static_cast<int>(b) + 2);
      skin.joints.push_back(static_cast<int>(b) + 1);
      m.nodes.resize(b + 2);
      m.nodes[b + 1] = joint;
    }
    m.skins.push_back(skin);
  }
  if (m.nodes.empty()) m.nodes.resize(1);
  m.nodes[0] = node;
  tinygltf::Scene scene;
  scene.nodes = {0};
  if (with_skin && !bones.empty()) scene.nodes.push_back(1);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  tinygltf::TinyGLTF w;
  return w.WriteGltfSceneToFile(&m, path, true, true, false, true);
}

TEST(GltfTemplate, BadFilesFailWithOneLineNamingTheFile) {
  const fs::path dir = TempDir("bad");
  std::string error;
  SkinnedMesh read;
  read.labels = {42};  // unchanged on failure
  auto expect_fail = [&](const std::string& path, const std::string& words) {
    error.clear();
    EXPECT_FALSE(ReadGltfTemplate(path, GltfTemplateOptions{}, &read, &error)) << path;
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find(words), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    EXPECT_EQ(read.labels, std::vector<int>{42});
  };
  expect_fail((dir / "absent.glb").string(), "no such file");
  std::ofstream((dir / "garbage.glb").string()) << "this is not glTF";
  expect_fail((dir / "garbage.glb").string(), "not a readable glTF");
  ASSERT_TRUE(WriteTinyGltf((dir / "noskin.glb").string(), false, {}));
  expect_fail((dir / "noskin.glb").string(), "no skinned mesh");
  ASSERT_TRUE(WriteTinyGltf((dir / "nojoints.glb").string(), true, {}));
  // tinygltf itself rejects a skin without "joints" (required by the spec).
  expect_fail((dir / "nojoints.glb").string(), "not a readable glTF 2.0 file");
  ASSERT_TRUE(WriteTinyGltf((dir / "few.glb").string(), true, {"Hips", "Spine", "Head"}));
  expect_fail((dir / "few.glb").string(), "chest, neck, left_shoulder");
  // The template without toes: the error names exactly the missing toes.
  SkinnedMesh no_toes = Template();
  for (int j : {14, 18}) no_toes.skeleton.names[j] = "toe_tip_" + std::to_string(j);
  ASSERT_TRUE(WriteGltfTemplate((dir / "notoes.glb").string(), no_toes, &error)) << error;
  expect_fail((dir / "notoes.glb").string(), "standard joints left_toe, right_toe (");
  // A left knee hanging below the right hip.
  SkinnedMesh crossed = Template();
  std::swap(crossed.skeleton.names[12], crossed.skeleton.names[16]);
  ASSERT_TRUE(WriteGltfTemplate((dir / "crossed.glb").string(), crossed, &error)) << error;
  expect_fail((dir / "crossed.glb").string(), "hangs below");
  EXPECT_THROW(ReadGltfTemplate((dir / "x.glb").string(), GltfTemplateOptions{}, nullptr, &error),
               std::invalid_argument);
  GltfTemplateOptions bad;
  bad.min_weight = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  fs::remove_all(dir);
}

// The studio template as a .glb, changed by `edit` through tinygltf and written again.
std::string EditedTemplate(const fs::path& dir, const std::string& name,
                           const std::function<void(tinygltf::Model*)>& edit) {
  const std::string path = (dir / name).string();
  std::string error, warn;
  EXPECT_TRUE(WriteGltfTemplate(path, Template(), &error)) << error;
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &error, &warn, path)) << error;
  edit(&model);
  EXPECT_TRUE(loader.WriteGltfSceneToFile(&model, path, true, true, false, true));
  return path;
}

int PositionAccessor(const tinygltf::Model& m) {
  return m.meshes[0].primitives[0].attributes.at("POSITION");
}

TEST(GltfTemplate, ImplausibleAccessorsAreRefusedBeforeAllocating) {
  const fs::path dir = TempDir("accessors");
  SkinnedMesh read;
  std::string error;
  const std::string huge = EditedTemplate(dir, "huge.glb", [](tinygltf::Model* m) {
    m->accessors[static_cast<size_t>(PositionAccessor(*m))].count = 1000000000000;
  });
  EXPECT_FALSE(ReadGltfTemplate(huge, GltfTemplateOptions{}, &read, &error));
  EXPECT_EQ(error.rfind(huge + ": ", 0), 0u) << error;
  const std::string no_view = EditedTemplate(dir, "noview.glb", [](tinygltf::Model* m) {
    m->accessors[static_cast<size_t>(PositionAccessor(*m))].bufferView = 99;
  });
  EXPECT_FALSE(ReadGltfTemplate(no_view, GltfTemplateOptions{}, &read, &error));
  EXPECT_EQ(error.rfind(no_view + ": ", 0), 0u) << error;
  fs::remove_all(dir);
}

TEST(GltfTemplate, NodeThatIsItsOwnChildIsRefused) {
  // Found by fuzz/gltf_template: the scene walk never ended on this hierarchy.
  const fs::path dir = TempDir("cycle");
  const std::string path = EditedTemplate(
      dir, "cycle.glb", [](tinygltf::Model* m) { m->nodes[1].children.push_back(1); });
  SkinnedMesh read;
  std::string error;
  EXPECT_FALSE(ReadGltfTemplate(path, GltfTemplateOptions{}, &read, &error));
  EXPECT_NE(error.find(path + ": node hierarchy is not a forest (node 1)"), std::string::npos)
      << error;
  fs::remove_all(dir);
}

TEST(GltfTemplate, VertexAt1e30IsNamed) {
  const fs::path dir = TempDir("far");
  const std::string far = EditedTemplate(dir, "far.glb", [](tinygltf::Model* m) {
    const tinygltf::Accessor& acc = m->accessors[static_cast<size_t>(PositionAccessor(*m))];
    const tinygltf::BufferView& view = m->bufferViews[static_cast<size_t>(acc.bufferView)];
    const float big = 1e30f;
    std::memcpy(m->buffers[0].data.data() + view.byteOffset + acc.byteOffset + 12 * 5 + 4, &big, 4);
  });
  SkinnedMesh read;
  std::string error;
  EXPECT_FALSE(ReadGltfTemplate(far, GltfTemplateOptions{}, &read, &error));
  EXPECT_NE(error.find(far + ": mesh"), std::string::npos) << error;
  EXPECT_NE(error.find("vertex 5 is not finite or beyond +-1e6"), std::string::npos) << error;
  fs::remove_all(dir);
}

// Blender 3.4 imports our .glb and exports it again with its own glTF exporter (bones get
// Blender's rest orientations, the mesh is re-indexed and parented to an armature node); the
// re-export reads back as the same template.
constexpr const char* kBlenderScript = R"PY(
import bpy, numpy, sys
# Debian 12's Blender 3.4 glTF add-on still uses numpy.bool, removed in numpy 1.24 (Debian's):
# restore the alias (it was the builtin bool), as tests/deform/blender_check.py does.
if not hasattr(numpy, "bool") or "bool" in getattr(numpy, "__former_attrs__", {}):
    numpy.bool = bool
argv = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=argv[0])
bpy.ops.export_scene.gltf(filepath=argv[1], export_format='GLB', export_skins=True,
                          export_animations=False, export_normals=False, export_texcoords=False,
                          export_materials='NONE')
)PY";

TEST(GltfTemplate, BlenderReExportReadsBack) {
  if (std::system("blender --version > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "Blender is not installed";
  const fs::path dir = TempDir("blender");
  std::string error;
  ASSERT_TRUE(WriteGltfTemplate((dir / "ours.glb").string(), Template(), &error)) << error;
  std::ofstream((dir / "reexport.py").string()) << kBlenderScript;
  const std::string cmd = "blender -b --factory-startup --python-exit-code 1 --python " +
                          (dir / "reexport.py").string() + " -- " + (dir / "ours.glb").string() +
                          " " + (dir / "blender.glb").string() + " > " +
                          (dir / "blender.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "see " << (dir / "blender.log");
  SkinnedMesh read;
  GltfTemplateReport report;
  ASSERT_TRUE(ReadGltfTemplate((dir / "blender.glb").string(), GltfTemplateOptions{}, &read, &error,
                               &report))
      << error;
  std::cerr << report.BriefReport() << "\n";
  const SkinnedMesh& body = Template();
  ASSERT_EQ(read.num_vertices(), body.num_vertices()) << report.BriefReport();
  EXPECT_EQ(read.mesh.F.rows(), body.mesh.F.rows());
  EXPECT_LT((read.skeleton.RestPositions() - body.skeleton.RestPositions()).cwiseAbs().maxCoeff(),
            kFloatPositionTolerance);
  // Blender re-indexes vertices: match each read vertex to the original at the same place.
  std::vector<int> original(read.num_vertices(), -1);
  double worst_match = 0;
  for (int v = 0; v < read.num_vertices(); ++v) {
    Eigen::Index best;
    const double d =
        (body.mesh.V.rowwise() - read.mesh.V.row(v)).rowwise().squaredNorm().minCoeff(&best);
    original[v] = static_cast<int>(best);
    worst_match = std::max(worst_match, std::sqrt(d));
  }
  EXPECT_LT(worst_match, kFloatPositionTolerance);
  const Pose pose = RandomPose(kNumStandardJoints, 7);
  const Eigen::MatrixX3d pa = SkinVertices(body, pose), pb = SkinVertices(read, pose);
  double worst = 0;
  for (int v = 0; v < read.num_vertices(); ++v)
    worst = std::max(worst, (pb.row(v) - pa.row(original[v])).norm());
  std::cerr << "posed Blender re-export vs template: max vertex distance " << worst << " m\n";
  // Blender's exporter stores float weights, keeps 4 influences and renormalizes them, as ours.
  EXPECT_LT(worst, 10 * kFloatPositionTolerance);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
