#pragma once
/// Registration of a BVH skeleton and a scan that was not made for it: the scan is turned into
/// the skeleton's world (z up, metres, facing the skeleton's front at the reference frame) from
/// its anatomy (deform/scan_anatomy.h), and the skeleton is posed and scaled into the scan's
/// rest pose (a T-pose skeleton into an A-pose scan and the reverse): first its limb joints
/// rotated and each bone chain (torso, two arms, two legs) scaled so the bones run through the
/// scan's limbs (closest-point fit of the bone segments to surface samples); then each limb's
/// joints placed at the scan's own joint centres from its cross-sections (deform/limb_profile.h:
/// elbows and knees, wrists and ankles) and its trunk (deform/trunk_landmarks.h: hips on the
/// thighs' axes above the crotch, shoulders over the armpits; both pairs mirrored about the
/// scan's sagittal plane), every limb bone given the scan's length and turned by the least rotation
/// from its BVH rest direction. The motion keeps the BVH's rotations on those bone lengths.
/// Precompute only: the per-frame deformation is untouched.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/alignment.h"
#include "deform/bvh.h"
#include "deform/mesh_io.h"
#include "deform/scan_anatomy.h"

namespace mvcap {

struct BvhRegistrationOptions {
  /// Length unit of the BVH: "" (from the skeleton's height: the unit making it closest to a
  /// person's), or m, cm, mm, in, cmu (CMU's conversions: inches / 0.45).
  std::string bvh_units;
  bool fit_rest_pose = true;  ///< else only the rigid placement and one overall scale
  /// Start the fit from the BVH's rest pose (all joint rotations zero, the root where the
  /// reference frame has it): a skeleton's neutral stance, whatever the reference frame's pose.
  /// Else from the reference frame's pose.
  bool start_from_rest_pose = true;
  /// Hold the joints below the wrists (fingers, a thumb) at their rest-pose rotation in every
  /// frame, so the hands move rigidly with the wrists. The fit does not pose a skeleton's
  /// fingers into the scan's, so their rotations from the rest pose have no meaning on the
  /// scan's hand, and mocap's finger channels are noise more often than not (CMU's thumbs turn
  /// by up to 90 degrees between neighbouring frames).
  bool rigid_hands = true;
  /// With rigid_hands, the joints from a wrist to its hand's tip (the longest finger's end)
  /// keep their motion: the hand turns as the BVH's hand does, the other fingers (a thumb)
  /// ride with it.
  bool hand_follows_longest_finger = true;
  /// After the chain fit, place each limb's middle and end joints (elbows, wrists, knees,
  /// ankles) at the scan's own joint centres from its cross-sections (deform/limb_profile.h)
  /// and give each bone the scan's length; else every bone keeps its chain's scale.
  bool joints_from_sections = true;
  /// The fitted rest pose turns each fitted bone by the least rotation from its BVH rest
  /// direction (no twist about the bone); else by the fit's two angles per joint.
  bool minimal_swing = true;
  /// With minimal_swing and joints_from_sections, each wrist also turns by the least rotation
  /// from the BVH hand's direction (wrist to the longest finger's end) onto the scan's hand
  /// (wrist to the centroid of the hand's sections), as a retargeting by bone directions turns
  /// every bone; else the hand keeps the BVH's angle to the forearm. Against Blender's skinning
  /// of the MakeHuman body (10 frames each, with mvcap animate's other defaults) the worst
  /// frame's mean distance goes from 3.73 to 3.39% of the height on CMU 94_01, 3.51 to 3.37% on
  /// 01_01 and 4.62 to 4.36% on 14_19, and the mean over the frames from 3.34 to 3.08, 2.83 to
  /// 3.03 and 3.25 to 3.19%: 01_01's other frames move away (within 3% of the height: 9 frames
  /// of 10 without, 5 with; 94_01 2 and 3, 14_19 6 and 6). No triangle folds (its 94 folded
  /// triangles on 01_01's hands came from markers on the thumbs, which the default markers now
  /// leave out).
  bool hands_from_sections = true;
  int section_samples = 30000;  ///< surface samples for the cross-sections
  int samples = 2000;           ///< surface samples of the scan for the fit
  unsigned seed = 11;
  /// Throws std::invalid_argument on an unknown unit or samples < 100.
  void Check() const;
};

struct BvhRegistrationSummary {
  std::string units, units_reason;
  std::string file_up;                      ///< the BVH file's up axis ("+y")
  Eigen::Vector3d skeleton_front_world;     ///< horizontal, unit
  double chain_scale[5] = {1, 1, 1, 1, 1};  ///< torso, left arm, right arm, left leg, right leg
  std::vector<std::string> fitted_joints;   ///< names of the rotated joints
  std::vector<double> fitted_angles_deg;    ///< their rotation angles (two per joint, as found)
  int rigid_hand_joints = 0;                ///< joints below the wrists held at rest (rigid_hands)
  double cost_before_m = 0.0, cost_after_m = 0.0;  ///< mean scan-to-bone + bone-outside distance
  int evaluations = 0;
  /// Per limb placed from its sections (left arm, right arm, left leg, right leg, as found):
  /// its upper and lower bone lengths, and how far the sections moved its middle and end
  /// joints along the limb from the chain fit (+: towards the limb's end).
  std::vector<double> placed_bone_lengths_m, placed_shifts_m;
  double placement_residual_m = 0.0;  ///< RMS distance of the placed joints to their centres
  /// The trunk's landmarks found (deform/trunk_landmarks.h) and per placed limb where its root
  /// came from ("crotch", "thigh axis", "armpit", "chain fit").
  bool crotch_found = false;
  int armpits_found = 0;
  std::vector<std::string> placed_roots_from;
  int hands_from_sections = 0;         ///< wrists turned onto the scan's hand direction
  std::vector<double> hand_turns_deg;  ///< their turns from the forearm's swing alone
  std::string BriefReport() const;
};

/// What the motion becomes: offsets scaled per chain, the root trajectory scaled with the legs
/// about the reference frame and moved by the fit, and one frame appended at the end
/// (`reference_frame`) holding the fitted rest pose (only the fitted joints' rotation channels
/// differ from the original reference frame). Frames 0..N-1 are the original motion on the
/// scaled skeleton, with the joints below the wrists held at the rest pose (rigid_hands).
struct RegisteredBvh {
  BvhMotion motion;
  int reference_frame = -1;
  BoneTemplateOptions template_options;  ///< the unit and the file-to-world rotation found
  Similarity3d world_from_scan;          ///< scan coordinates -> world metres
  Eigen::Vector3d front_world = Eigen::Vector3d::UnitY();  ///< the skeleton's front at rest
  /// Per joint of motion (or empty: no hand follows a finger): 1 for each wrist and the joints
  /// below it off the chain to its hand's tip (rigid_hands with hand_follows_longest_finger).
  /// Their bones (a CMU thumb and the wrist's bone to it) keep the wrist's turn while the
  /// chain's bones also turn by the BVH's finger channels (25-35 degrees on CMU 01_01).
  std::vector<char> off_hand_chain;
};

/// Finds the BVH's unit and up axis (from its joint names: head above the feet; left/right
/// from the names, checked by the toes pointing forward), places the scan (its anatomy from
/// FindScanAnatomy) on the skeleton's reference frame, then fits the skeleton into the scan.
/// Returns false with one line when the joint names do not give a head, two feet and left and
/// right joints, when the toes point backward of the named left/right (mirrored names), or
/// when the reference frame is out of range.
bool RegisterBvhToScan(const BvhMotion& motion, int reference_frame, const TriMesh& scan,
                       const ScanAnatomy& anatomy, const BvhRegistrationOptions& options,
                       RegisteredBvh* out, BvhRegistrationSummary* summary, std::string* error);

}  // namespace mvcap
