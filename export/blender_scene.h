#pragma once
/// A whole take as one Blender scene, built by Debian's `blender` (3.4) running the script
/// shipped with mvcap (export/blender_scene.py): the rig's cameras, the floor, the tracked
/// skeleton, the animated scan and the moving template on the take's timeline (source frame k at
/// scene frame k, scene fps = the take's; docs/conventions.md "Timeline" and "glTF axes"), saved
/// as a .blend and optionally written as Alembic (point caches and cameras) and FBX (armature
/// with its animation, the scan with its animation as shape keys) by Blender's own exporters.

#include <string>
#include <vector>

namespace mvcap {

/// The files of a results folder that a Blender scene is built from. FindTakeResults fills it.
struct TakeResults {
  std::string bvh;            ///< motion.bvh of `mvcap track` ("" if none)
  std::string joints_csv;     ///< joints.csv beside it ("" if none)
  std::string template_dir;   ///< template_mesh/ beside it ("" if none)
  std::string animation_glb;  ///< animation.glb of `mvcap animate` ("" if none)
  std::string animation_pc2;  ///< animation.pc2 (with rest_ply) when there is no .glb
  std::string rest_ply;       ///< rest.ply beside the .pc2
  std::string rig;            ///< rig.yaml in the folder or its calibration/ ("" if none)
  double fps = 0.0;           ///< timeline fps (track report, BVH frame time, animate report)
  int first_frame = 0;        ///< first tracked (or animated) source frame
  int last_frame = 0;         ///< last one
};

/// Looks for a take's results in `dir` and its direct subfolders (the layout of `mvcap demo`:
/// tracking/, animation/, calibration/; or one stage's output folder): motion.bvh + joints.csv +
/// template_mesh/ + report.json of `mvcap track`, animation.glb (or animation.pc2 + rest.ply) +
/// report.json of `mvcap animate`, rig.yaml. The first match in sorted folder order wins. The
/// timeline comes from the reports' `timeline` ({fps, first_frame, frames}), else from the BVH's
/// frame time and frame count and the animation's source frames. Returns false with one line
/// naming `dir` when it holds neither a motion nor an animation, or a report is unreadable.
bool FindTakeResults(const std::string& dir, TakeResults* results, std::string* error);

/// Options of BuildBlenderScene.
struct BlenderSceneOptions {
  std::string results_dir;          ///< required: see FindTakeResults
  std::string take_dir;             ///< optional: the take, for the cameras' videos as backgrounds
  std::string rig;                  ///< optional: rig.yaml (default: the one in results_dir)
  std::string blend;                ///< required: the .blend to write
  std::string abc;                  ///< optional: Alembic file to write
  std::string fbx;                  ///< optional: FBX file to write
  std::string blender = "blender";  ///< the Blender executable
  std::string script;               ///< the scene script (default: LocateBlenderSceneScript())
  bool floor = true;                ///< add a 10 m x 10 m floor plane at z = 0

  /// Throws std::invalid_argument when results_dir or blend is empty.
  void Check() const;
};

/// What BuildBlenderScene built.
struct BlenderSceneSummary {
  TakeResults results;
  std::vector<std::string> cameras;  ///< camera objects, named as in rig.yaml
  std::vector<std::string> objects;  ///< every object of the scene, by name
  std::vector<std::string> written;  ///< the files written (.blend, .abc, .fbx)
  std::string blender_version;       ///< as Blender reports it
  double seconds = 0.0;              ///< wall time of the Blender run
  std::string BriefReport() const;
};

/// The scene script: $MVCAP_BLENDER_SCRIPT if set, else share/mvcap/blender_scene.py beside the
/// running executable's folder (installed), else the source tree's export/blender_scene.py.
std::string LocateBlenderSceneScript();

/// Builds the scene: finds the results (FindTakeResults), reads the rig (calibration/rig.h) and,
/// with take_dir, the take's videos; converts a PC2 animation and the template_mesh/ frames to
/// morph-target .glb files in a temporary folder (deform/animation_io.h: the glTF importer then
/// keys frame k at scene frame k); runs `blender -b --factory-startup --python script -- job`
/// and renames the outputs into place. Blender's importer bugs on Debian 12 are worked around
/// in the script (BVH `open(..., 'rU')` under Python 3.11; the glTF importer's `numpy.bool`
/// under numpy 1.24). Returns false with one line naming the file or Blender's last error line
/// (and its log, kept next to the .blend as .log) on failure; existing outputs stay untouched.
/// Throws std::invalid_argument when options are invalid.
bool BuildBlenderScene(const BlenderSceneOptions& options, BlenderSceneSummary* summary,
                       std::string* error);

}  // namespace mvcap
