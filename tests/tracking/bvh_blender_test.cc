// The exported motion.bvh imported into Blender (headless) puts the joints where joints.csv
// says, the right way up. Labelled `slow`; skips when Blender is not installed.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "studio/body_generator.h"
#include "studio/motion.h"
#include "tracking/track_io.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

constexpr const char* kScript = R"PY(
import bpy, builtins, json, sys
# Debian's Blender 3.4 runs Python 3.11, where the BVH add-on's open(path, 'rU') is invalid.
_open = builtins.open
builtins.open = lambda f, mode='r', *a, **k: _open(f, mode.replace('U', ''), *a, **k)
argv = sys.argv[sys.argv.index("--") + 1:]
bvh, out = argv[0], argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=bvh, global_scale=1.0, axis_forward='-Z', axis_up='Y',
                        rotate_mode='NATIVE', update_scene_fps=False, update_scene_duration=True)
obj = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
scene = bpy.context.scene
frames = []
first, last = obj.animation_data.action.frame_range
for f in range(int(round(first)), int(round(last)) + 1):
    scene.frame_set(f)
    frames.append({b.name: list(obj.matrix_world @ b.head) for b in obj.pose.bones})
json.dump(frames, open(out, "w"))
)PY";

TEST(BvhBlender, JointsLandWhereJointsCsvSays) {
  if (std::system("blender --version > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "Blender is not installed";
  const fs::path dir = fs::temp_directory_path() / ("mvcap_bvh_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const Skeleton skeleton = BodySkeleton(BodyParams::Template());
  const std::vector<Pose> poses = PerformanceMotion(skeleton, 48, 25.0);
  std::vector<int> frames;
  std::vector<Eigen::MatrixX3d> joints;
  for (size_t f = 0; f < poses.size(); ++f) {
    frames.push_back(static_cast<int>(f));
    joints.push_back(JointPositions(skeleton, poses[f]));
  }
  std::string error;
  ASSERT_TRUE(WriteBvh((dir / "motion.bvh").string(), skeleton, poses, 1.0 / 25, &error)) << error;
  ASSERT_TRUE(
      WriteJointsCsv((dir / "joints.csv").string(), frames, joints, skeleton.names, &error));
  std::ofstream((dir / "dump.py").string()) << kScript;
  const std::string cmd = "blender -b --factory-startup --python " + (dir / "dump.py").string() +
                          " -- " + (dir / "motion.bvh").string() + " " +
                          (dir / "blender.json").string() + " > " + (dir / "blender.log").string() +
                          " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "see " << (dir / "blender.log");
  std::map<int, Eigen::MatrixX3d> csv;
  ASSERT_TRUE(ReadJointsCsv((dir / "joints.csv").string(), skeleton.names, &csv, &error)) << error;
  std::ifstream in((dir / "blender.json").string());
  const nlohmann::json bl = nlohmann::json::parse(in);
  ASSERT_EQ(bl.size(), poses.size());
  constexpr double kTolerance = 0.01;  // the issue's 1 cm
  double worst = 0;
  for (size_t f = 0; f < poses.size(); ++f)
    for (int j = 0; j < skeleton.num_joints(); ++j) {
      const std::string name = j == 0 ? "Hips" : skeleton.names[j];
      ASSERT_TRUE(bl[f].contains(name)) << name;
      const Eigen::Vector3d b(bl[f][name][0], bl[f][name][1], bl[f][name][2]);
      worst = std::max(worst, (b - csv[f].row(j).transpose()).norm());
    }
  std::cerr << "worst Blender-vs-joints.csv distance " << worst << " m\n";
  EXPECT_LT(worst, kTolerance);
  // The right way up: the head above the pelvis above the ankles in Blender's z-up world.
  EXPECT_GT(bl[0]["head"][2].get<double>(), bl[0]["Hips"][2].get<double>());
  EXPECT_GT(bl[0]["Hips"][2].get<double>(), bl[0]["left_ankle"][2].get<double>());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
