// `mvcap animate`: drive a scan with a moving template by guided deformation interpolation
// (deform/guided_deformation.h; de Aguiar et al. 2007, Sect. 3.3 and 4.1).

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "apps/commands.h"
#include "apps/log.h"
#include "apps/outputs.h"
#include "deform/alignment.h"
#include "deform/animate_sequence.h"
#include "deform/animation_io.h"
#include "deform/bone_rotation_regions.h"
#include "deform/bvh.h"
#include "deform/bvh_registration.h"
#include "deform/guided_deformation.h"
#include "deform/joint_names.h"
#include "deform/laplacian.h"
#include "deform/largest_component.h"
#include "deform/markers.h"
#include "deform/mesh_io.h"
#include "deform/point_grid.h"
#include "deform/scan_anatomy.h"
#include "deform/scan_import.h"
#include "deform/skeleton.h"
#include "deform/skinned_mesh.h"
#include "deform/template_rotations.h"
#include "deform/trc.h"
#include "deform/trc_registration.h"
#include "pipeline/stored_precompute.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

struct AnimateArgs {
  std::string scan, template_seq, bvh, trc, markers, frames, out, format = "glb";
  std::string template_skin;  // skinned template JSON sidecar (for default markers)
  bool preserve_volume = false;
  bool no_align = false;
  bool no_repair = false;
  bool largest_component = false;
  std::string scan_up, scan_front, scan_units, bvh_units;
  bool no_rest_fit = false;
  bool hands_from_scan = false;  // the default; accepted for scripts
  bool hands_from_bvh = false;
  bool no_rereference = false;
  bool tree_rotations = false;
  bool no_hand_markers = false;
  bool mid_bone_markers = false;  // the default with --bvh; accepted for scripts
  bool joint_markers = false;
  bool no_bone_regions = false;
  double bone_region_margin = 0.25;
  int rigidity_rounds = -1;  // -1: 1 with --bvh, else 0
  int max_markers = 65;
  int reference = -1;
  double fps = 0.0;
  // Stored precompute (pipeline/stored_precompute.h): write only precompute.bin, or read it.
  bool precompute_only = false;
  std::string load_precompute;
};

[[noreturn]] void Fail(const std::string& message) { throw CommandError{message}; }

// --frames as given: a range START:END[:STEP] (END exclusive) or a list N1,N2,...
struct FrameSpec {
  bool all = true, range = false;
  int start = 0, end = 0, step = 1;
  std::vector<int> list;
};

// One frame number of --frames; bad usage (exit 2) when it does not fit an int.
int FrameNumber(const std::string& text, const std::string& spec) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno == ERANGE || *end != '\0' || v > std::numeric_limits<int>::max())
    UsageError("--frames " + spec + ": frame number " + text + " is out of range");
  return static_cast<int>(v);
}

// Parses --frames; every error is bad usage (exit 2), found before any work.
FrameSpec ParseFrameSpec(const std::string& spec) {
  FrameSpec f;
  if (spec.empty()) return f;
  f.all = false;
  std::smatch m;
  if (std::regex_match(spec, m, std::regex(R"((\d+):(\d+)(?::(\d+))?)"))) {
    f.range = true;
    f.start = FrameNumber(m[1], spec);
    f.end = FrameNumber(m[2], spec);
    f.step = m[3].matched ? FrameNumber(m[3], spec) : 1;
    if (f.step <= 0 || f.end <= f.start)
      UsageError("--frames " + spec + ": need START < END and STEP > 0");
  } else if (std::regex_match(spec, std::regex(R"(\d+(,\d+)*)"))) {
    std::stringstream ss(spec);
    std::string item;
    while (std::getline(ss, item, ',')) f.list.push_back(FrameNumber(item, spec));
  } else {
    UsageError("--frames " + spec + ": expected START:END[:STEP] or N1,N2,...");
  }
  return f;
}

// "START:END[:STEP]" (END exclusive) or "N1,N2,..." over the available source frames.
std::vector<int> SelectFrames(const std::string& spec, const std::vector<int>& available) {
  const FrameSpec f = ParseFrameSpec(spec);
  if (f.all) return available;
  const std::set<int> have(available.begin(), available.end());
  std::vector<int> out;
  if (f.range) {
    for (int frame : available)
      if (frame >= f.start && frame < f.end && (frame - f.start) % f.step == 0)
        out.push_back(frame);
  } else {
    for (int frame : f.list) {
      if (!have.count(frame))
        Fail("--frames: source frame " + std::to_string(frame) + " does not exist");
      out.push_back(frame);
    }
  }
  if (out.empty()) Fail("--frames " + spec + " selects no frame");
  return out;
}

// The moving template: rest points (the reference pose), optional faces, per-frame points,
// and what default markers need.
struct MovingTemplate {
  Eigen::MatrixX3d rest;
  Eigen::MatrixX3i faces;  // empty for a point cloud (TRC)
  std::vector<int> source_frames;
  std::vector<Eigen::MatrixX3d> frames;
  std::vector<int> labels;
  Eigen::MatrixX3d joints;
  std::vector<int> parents;
  std::vector<char> hand_joints;     // per joint: below a wrist (a skeleton's finger joints)
  std::vector<char> off_hand_chain;  // per joint or empty: RegisteredBvh::off_hand_chain
  Eigen::Vector3d front = Eigen::Vector3d::UnitY();  // the template's front (default markers)
  bool registered = false;     // the scan was moved onto the template (skip the PCA alignment)
  std::vector<char> off_body;  // per point of a TRC: not on the scan's surface (no partner)
  double fps = 25.0;
  std::string description;
};

// The timeline fps of a tracked template sequence: `timeline.fps` of the report.json that
// `mvcap track` writes beside template_mesh/, or 25 when there is none.
double TrackedFps(const std::string& template_seq) {
  fs::path seq(template_seq);
  if (seq.filename().empty()) seq = seq.parent_path();  // a trailing '/'
  const fs::path report = seq.parent_path() / "report.json";
  std::ifstream in(report);
  if (!in) return 25.0;
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("timeline")) return 25.0;
  return j["timeline"].value("fps", 25.0);
}

MovingTemplate LoadTemplateSequence(const AnimateArgs& a) {
  MovingTemplate t;
  std::map<int, std::string> files;
  if (!fs::is_directory(a.template_seq)) Fail(a.template_seq + ": no such template directory");
  for (const auto& e : fs::directory_iterator(a.template_seq)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, std::regex(R"(\d{6}\.ply)")))
      files[std::stoi(name.substr(0, 6))] = e.path().string();
  }
  if (files.empty()) Fail(a.template_seq + ": no NNNNNN.ply template frames");
  std::vector<int> available;
  for (const auto& [f, p] : files) available.push_back(f);
  t.source_frames = SelectFrames(a.frames, available);
  const int ref = a.reference >= 0 ? a.reference : available.front();
  if (!files.count(ref))
    Fail(a.template_seq + ": reference frame " + std::to_string(ref) + " missing");
  std::string error;
  TriMesh mesh;
  if (!ReadMesh(files[ref], &mesh, &error)) Fail(error);
  t.rest = mesh.V;
  t.faces = mesh.F;
  for (int f : t.source_frames) {
    TriMesh m;
    if (!ReadMesh(files[f], &m, &error)) Fail(error);
    if (m.V.rows() != t.rest.rows())
      Fail(files[f] + ": " + std::to_string(m.V.rows()) + " vertices, the reference frame has " +
           std::to_string(t.rest.rows()));
    t.frames.push_back(m.V);
  }
  if (!a.template_skin.empty()) {
    std::ifstream in(a.template_skin);
    nlohmann::json j;
    try {
      in >> j;
    } catch (const std::exception&) {
      Fail(a.template_skin + ": not valid JSON");
    }
    const std::string ply =
        (fs::path(a.template_skin).parent_path() / j.value("mesh", "")).string();
    SkinnedMesh skinned;
    if (!ReadSkinnedMesh(ply, a.template_skin, &skinned, &error)) Fail(error);
    if (skinned.num_vertices() != t.rest.rows())
      Fail(a.template_skin + ": skinned template has another vertex count than the sequence");
    // The skinned template's rest pose is the reference (the scan's pose), not a sequence frame.
    if (a.reference < 0) t.rest = skinned.mesh.V;
    t.labels = skinned.labels;
    t.joints = skinned.skeleton.RestPositions();
    t.parents = skinned.skeleton.parents;
  }
  t.fps = a.fps > 0 ? a.fps : TrackedFps(a.template_seq);
  t.description = a.template_seq;
  return t;
}

// The scan's anatomy from the options (--scan-up, --scan-front, --scan-units).
ScanAnatomy FindAnatomy(const AnimateArgs& a, const TriMesh& scan) {
  ScanAnatomyOptions options;
  std::string error;
  if (!a.scan_up.empty() && !ParseAxis(a.scan_up, &options.given_up, &error))
    Fail("--scan-up: " + error);
  if (!a.scan_front.empty() && !ParseAxis(a.scan_front, &options.given_front, &error))
    Fail("--scan-front: " + error);
  options.units = a.scan_units;
  ScanAnatomy anatomy;
  if (!FindScanAnatomy(scan, options, &anatomy, &error)) Fail(a.scan + ": " + error);
  spdlog::info("{}: {}", a.scan, anatomy.BriefReport());
  return anatomy;
}

// A BVH's default markers in rings at mid-bone, away from the joints' folds, unless
// --joint-markers.
bool MidBoneRings(const AnimateArgs& a) { return !a.bvh.empty() && !a.joint_markers; }

// The BVH's bones as the moving template. Unless --no-align, the skeleton and the scan are
// registered first: the scan moves into the skeleton's world (z up, metres) and the skeleton is
// posed and scaled into the scan's rest pose (deform/bvh_registration.h).
MovingTemplate LoadBvh(const AnimateArgs& a, TriMesh* scan) {
  MovingTemplate t;
  BvhMotion motion;
  std::string error;
  if (!ReadBvh(a.bvh, &motion, &error)) Fail(error);
  std::vector<int> available(motion.num_frames());
  std::iota(available.begin(), available.end(), 0);
  t.source_frames = SelectFrames(a.frames, available);
  int ref = a.reference >= 0 ? a.reference : 0;
  if (ref >= motion.num_frames()) Fail(a.bvh + ": reference frame out of range");
  BoneTemplateOptions options;
  if (!a.no_align) {
    const ScanAnatomy anatomy = FindAnatomy(a, *scan);
    BvhRegistrationOptions ro;
    ro.bvh_units = a.bvh_units;
    ro.fit_rest_pose = !a.no_rest_fit;
    ro.hands_from_sections = !a.hands_from_bvh;
    ro.start_from_rest_pose = a.reference < 0;
    RegisteredBvh registered;
    BvhRegistrationSummary summary;
    if (!RegisterBvhToScan(motion, ref, *scan, anatomy, ro, &registered, &summary, &error))
      Fail(a.bvh + ": " + error);
    spdlog::info("{}: {}", a.bvh, summary.BriefReport());
    scan->V = registered.world_from_scan.Apply(scan->V);
    motion = std::move(registered.motion);
    ref = registered.reference_frame;
    options = registered.template_options;
    t.front = registered.front_world;
    t.off_hand_chain = registered.off_hand_chain;
    t.registered = true;
  }
  options.middle_ring = MidBoneRings(a);
  BoneTemplate(motion, t.source_frames, ref, options, &t.rest, &t.faces, &t.labels, &t.frames);
  t.joints = BvhJointPositions(motion, ref, options);
  for (const auto& j : motion.joints) t.parents.push_back(j.parent);
  {
    std::vector<std::string> names;
    for (const auto& j : motion.joints) names.push_back(j.name);
    const std::vector<int> match = MatchStandardJoints(names, t.parents);
    t.hand_joints.assign(motion.joints.size(), 0);
    for (StandardJoint w : {StandardJoint::kLeftWrist, StandardJoint::kRightWrist}) {
      const int wrist = match[static_cast<int>(w)];
      if (wrist < 0) continue;
      for (size_t j = 0; j < motion.joints.size(); ++j)
        for (int a = t.parents[j]; a >= 0; a = t.parents[a])
          if (a == wrist) t.hand_joints[j] = 1;
    }
  }
  t.fps = a.fps > 0 ? a.fps : 1.0 / motion.frame_time_s;
  t.description = a.bvh;
  return t;
}

// The TRC's markers as a moving point cloud. Unless --no-align, the markers and the scan are
// registered first (deform/trc_registration.h): both turned into one world (z up, metres), the
// pelvis and thorax markers fitted rigidly to the scan's surface.
MovingTemplate LoadTrc(const AnimateArgs& a, TriMesh* scan) {
  MovingTemplate t;
  TrcData data;
  TrcReadOptions options;
  options.allow_truncated = true;
  std::string warning, error;
  if (!ReadTrc(a.trc, options, &data, &warning, &error)) Fail(error);
  if (data.truncated) spdlog::warn("{}; using the {} frames present", warning, data.num_frames());
  std::vector<int> available(data.num_frames());
  std::iota(available.begin(), available.end(), 0);
  t.source_frames = SelectFrames(a.frames, available);
  const int ref = a.reference >= 0 ? a.reference : 0;
  if (ref >= data.num_frames()) Fail(a.trc + ": reference frame out of range");
  t.rest = data.positions[ref];
  for (int f : t.source_frames) t.frames.push_back(data.positions[f]);
  if (!a.no_align) {
    const ScanAnatomy anatomy = FindAnatomy(a, *scan);
    RegisteredTrc registered;
    TrcRegistrationSummary summary;
    if (!RegisterTrcToScan(data, ref, *scan, anatomy, {}, &registered, &summary, &error))
      Fail(a.trc + ": " + error);
    spdlog::info("{}: {}", a.trc, summary.BriefReport());
    scan->V = registered.world_from_scan.Apply(scan->V);
    t.rest = registered.world_from_trc.Apply(t.rest);
    for (auto& f : t.frames) f = registered.world_from_trc.Apply(f);
    for (char on : registered.on_surface) t.off_body.push_back(!on);
  }
  t.fps = a.fps > 0 ? a.fps : data.data_rate_hz;
  t.description = a.trc;
  return t;
}

// The marker pairs: --markers, else the default set on the template's skeleton (partners on
// the marker's own body segment when the scan was registered onto it) or every point of a TRC.
std::vector<MarkerPair> ChooseMarkers(const AnimateArgs& a, const TriMesh& scan,
                                      const MovingTemplate& t) {
  std::string error;
  std::vector<MarkerPair> markers;
  const bool mid_bone_rings = MidBoneRings(a);
  if (!a.markers.empty()) {
    if (!ReadMarkers(a.markers, &markers, &error)) Fail(error);
  } else {
    std::vector<int> tv;
    if (t.joints.rows() > 0) {
      DefaultMarkerOptions marker_options;
      marker_options.front = t.front;
      marker_options.max_markers = a.max_markers;
      marker_options.mid_bone_rings = mid_bone_rings;
      // Below the wrists only on the chain each hand follows: its markers then turn as one.
      // Not for the joint layout, whose farthest-point subset then moves and loses volume.
      if (mid_bone_rings) marker_options.unmarked_joints = t.off_hand_chain;
      tv = DefaultTemplateMarkers(t.rest, t.labels, t.joints, t.parents, marker_options);
      if (a.no_hand_markers && !t.hand_joints.empty()) {
        std::vector<int> kept;
        for (int v : tv)
          if (!t.hand_joints[t.labels[v]]) kept.push_back(v);
        spdlog::info("{} default markers on finger bones left out (--no-hand-markers)",
                     tv.size() - kept.size());
        tv = std::move(kept);
      }
    } else if (!a.trc.empty()) {
      // Every marker present in the reference frame, skipping exact duplicates (some marker
      // sets export one marker under two names).
      for (Eigen::Index k = 0; k < t.rest.rows(); ++k) {
        if (!t.rest.row(k).allFinite() || (!t.off_body.empty() && t.off_body[k])) continue;
        bool duplicate = false;
        for (int j : tv) duplicate = duplicate || (t.rest.row(j) == t.rest.row(k));
        if (duplicate)
          spdlog::warn("{}: point {} duplicates an earlier one; not used", t.description, k);
        else
          tv.push_back(static_cast<int>(k));
      }
    } else {
      Fail("no --markers and no skeleton for default markers (give --template-skin)");
    }
    Eigen::MatrixX3d P(tv.size(), 3);
    for (size_t k = 0; k < tv.size(); ++k) P.row(k) = t.rest.row(tv[k]);
    std::vector<int> sv;
    if (t.registered) {
      // Partners on the marker's own body segment: each scan vertex takes the segment of the
      // closest template point.
      const PointGrid grid(t.rest, 0.05);
      std::vector<int> scan_labels(scan.V.rows()), marker_labels;
      for (Eigen::Index v = 0; v < scan.V.rows(); ++v) {
        int nearest = -1;
        grid.Nearest(scan.V.row(v).transpose(), &nearest);
        scan_labels[v] = t.labels[nearest];
      }
      for (int k : tv) marker_labels.push_back(t.labels[k]);
      if (mid_bone_rings) {
        // Each marker looks outward from its bone's axis (the nearest of the bones starting
        // at its label's joint).
        Eigen::MatrixX3d origins(tv.size(), 3);
        for (size_t k = 0; k < tv.size(); ++k) {
          const Eigen::Vector3d x = P.row(k).transpose(), a = t.joints.row(marker_labels[k]);
          double best = std::numeric_limits<double>::infinity();
          origins.row(k) = a.transpose();
          for (size_t c = 0; c < t.parents.size(); ++c) {
            if (t.parents[c] != marker_labels[k]) continue;
            const Eigen::Vector3d ab = t.joints.row(c).transpose() - a;
            const double s =
                std::clamp((x - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
            const Eigen::Vector3d o = a + s * ab;
            if ((x - o).norm() < best) best = (x - o).norm(), origins.row(k) = o.transpose();
          }
        }
        sv =
            ProposeScanPartnersAlongRays(P, origins, marker_labels, scan.V, scan_labels, t.parents);
      } else {
        sv = ProposeScanPartnersBySegment(P, marker_labels, scan.V, scan_labels, t.parents);
      }
    } else {
      sv = ProposeScanPartners(P, scan.V);
    }
    for (size_t k = 0; k < tv.size(); ++k) markers.push_back({tv[k], sv[k], 1.0});
    spdlog::info("{} default markers proposed", markers.size());
  }
  return markers;
}

// Writes the frames in --format and report.json into the staged output folder.
void WriteAnimateOutputs(const AnimateArgs& a, const TriMesh& scan, const MovingTemplate& t,
                         const std::vector<Eigen::MatrixX3d>& outputs,
                         const AnimationReport& report, const StagedFolder& staged) {
  std::string error;
  const fs::path stage = staged.path();
  auto stage_fail = [&](const std::string& message) { Fail(staged.InTermsOfTarget(message)); };
  if (a.format == "ply") {
    for (size_t i = 0; i < outputs.size(); ++i) {
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.ply", t.source_frames[i]);
      if (!WriteMesh((stage / name).string(), {outputs[i], scan.F}, &error)) stage_fail(error);
    }
  } else if (a.format == "pc2") {
    if (!WritePc2((stage / "animation.pc2").string(), outputs, t.source_frames.front(), 1.0,
                  &error))
      stage_fail(error);
    if (!WriteMesh((stage / "rest.ply").string(), scan, &error)) stage_fail(error);
  } else {
    std::vector<double> times;
    for (int f : t.source_frames) times.push_back(f / t.fps);
    if (!WriteGlbMorphAnimation((stage / "animation.glb").string(), scan.V, scan.F, outputs, times,
                                t.source_frames, t.fps, &error))
      stage_fail(error);
  }
  if (!WriteAnimationReport((stage / "report.json").string(), report, &error)) stage_fail(error);
}

// Usage errors (exit 2) before any work: one motion source, the format, the frame list, and
// an output that is or holds an input.
void CheckAnimateArgs(const AnimateArgs& a) {
  if (int(!a.template_seq.empty()) + int(!a.bvh.empty()) + int(!a.trc.empty()) != 1)
    UsageError("give exactly one of --template-seq, --bvh, --trc");
  if (a.format != "glb" && a.format != "pc2" && a.format != "ply")
    UsageError("--format must be glb, pc2 or ply");
  ParseFrameSpec(a.frames);  // its syntax and range, before any work
  RefuseOutputOverInputs({"--out", a.out}, {{"--scan", a.scan},
                                            {"--template-seq", a.template_seq},
                                            {"--template-skin", a.template_skin},
                                            {"--bvh", a.bvh},
                                            {"--trc", a.trc},
                                            {"--markers", a.markers},
                                            {"--load-precompute", a.load_precompute}});
}

// The scan body of --scan (its largest connected component with --largest-component), checked
// to be a mesh the deformation can take.
TriMesh LoadScan(const AnimateArgs& a) {
  std::string error;
  TriMesh scan;
  std::string note;
  if (!ReadScanBody(a.scan, &scan, &note, &error)) Fail(error);
  if (!note.empty()) spdlog::info("{}", note);
  if (a.largest_component) {
    // Drops helper geometry such as MakeHuman's; the outputs then hold only the kept vertices.
    int count = 0;
    TriMesh kept = LargestComponent(scan, &count);
    spdlog::info("{}: kept the largest of {} components ({} of {} vertices)", a.scan, count,
                 kept.V.rows(), scan.V.rows());
    scan = std::move(kept);
  }
  if (!CheckDeformableMesh(scan.F, static_cast<int>(scan.V.rows()), &error))
    Fail(a.scan + ": " + error);
  return scan;
}

// Template into the scan's frame (the scan does not move): its rest shape, frames and joints
// moved by the inverse of a PCA alignment of the scan onto the rest shape, unless --no-align,
// a TRC, or a template already registered onto the scan.
void AlignTemplateToScan(const AnimateArgs& a, const TriMesh& scan, MovingTemplate* t_out) {
  MovingTemplate& t = *t_out;
  std::string error;
  if (!a.no_align && a.trc.empty() && !t.registered) {
    Similarity3d template_from_scan;
    PcaAlignmentSummary summary;
    if (!PcaAlign(scan.V, t.rest, {}, &template_from_scan, &summary, &error)) Fail(error);
    spdlog::info("{}", summary.BriefReport());
    const Similarity3d scan_from_template = template_from_scan.Inverse();
    t.rest = scan_from_template.Apply(t.rest);
    for (auto& f : t.frames) f = scan_from_template.Apply(f);
    if (t.joints.rows() > 0) t.joints = scan_from_template.Apply(t.joints);
  }
}

// The guided deformation's options from the flags. No relaxation autotuning (a second
// factorization and timed solves) for the position factor of a precompute-only run, which is
// thrown away, nor for a chunk's: measured on the fixture scan it costs 1.0-1.7 s of a chunk's
// 3.0 s precompute, more than a 10% faster solve gains over a chunk's frames.
GuidedDeformation::Options DeformationOptions(const AnimateArgs& a) {
  GuidedDeformation::Options options;
  options.preserve_volume = a.preserve_volume;
  options.repair_flips = !a.no_repair;
  options.rereference = !a.no_rereference;
  options.local_rigidity_rounds = a.rigidity_rounds >= 0 ? a.rigidity_rounds
                                  : a.bvh.empty()        ? 0
                                                         : 1;
  if (a.precompute_only || !a.load_precompute.empty()) options.solver.autotune_relaxation = false;
  return options;
}

// With --bvh (unless --no-bone-regions): the scan vertices around the middle of each marked
// bone, which turn rigidly with that bone's markers (deform/bone_rotation_regions.h); else
// empty.
std::vector<int> RotationRegions(const AnimateArgs& a, const TriMesh& scan, const MovingTemplate& t,
                                 const std::vector<MarkerPair>& markers) {
  if (a.bvh.empty() || a.no_bone_regions || t.joints.rows() == 0) return {};
  std::vector<int> marker_joints;
  Eigen::MatrixX3d marker_positions(markers.size(), 3);
  for (size_t k = 0; k < markers.size(); ++k) {
    marker_joints.push_back(t.labels[markers[k].template_vertex]);
    marker_positions.row(static_cast<Eigen::Index>(k)) = t.rest.row(markers[k].template_vertex);
  }
  BoneRotationRegionOptions options;
  options.start_fraction = a.bone_region_margin;
  options.end_fraction = 1.0 - a.bone_region_margin;
  std::vector<int> regions =
      BoneRotationRegions(scan.V, t.joints, t.parents, marker_joints, marker_positions, options);
  const auto count = std::count_if(regions.begin(), regions.end(), [](int k) { return k >= 0; });
  spdlog::info(
      "rotation regions: {} of {} scan vertices turn rigidly with a bone's markers "
      "(the middle {:.0f}% of each marked bone)",
      count, regions.size(), 100 * (1 - 2 * a.bone_region_margin));
  return regions;
}

// Marker rotations from the template's surface around each marker when it has faces (a
// skeleton's bones, a tracked template) and --tree-rotations is not given: precomputes
// `surface_rotations` and returns true; else false (rotations from the marker tree).
bool PrecomputeSurfaceRotations(const AnimateArgs& a, const MovingTemplate& t,
                                const std::vector<MarkerPair>& markers,
                                TemplateMarkerRotations* surface_rotations) {
  std::string error;
  const bool use_surface = !a.tree_rotations && t.faces.rows() > 0;
  if (use_surface) {
    std::vector<int> template_markers;
    for (const MarkerPair& m : markers) template_markers.push_back(m.template_vertex);
    if (!surface_rotations->Precompute(t.rest, t.faces, template_markers, {}, &error))
      Fail(t.description + ": " + error);
  }
  spdlog::info("marker rotations from {}", use_surface ? "the template surface around each marker"
                                                       : "the markers' spanning tree");
  return use_surface;
}

// Every frame of `t` deformed with the precomputed `gd` into `outputs` (#V x 3 each), the
// figures into `report`, a progress bar on the way.
void AnimateFrames(const MovingTemplate& t, const std::vector<MarkerPair>& markers,
                   const TemplateMarkerRotations* surface_rotations, GuidedDeformation* gd,
                   std::vector<Eigen::MatrixX3d>* outputs, AnimationReport* report) {
  std::string error;
  std::vector<int> template_vertices;
  for (const MarkerPair& m : markers) template_vertices.push_back(m.template_vertex);
  AnimateSequenceInput input;
  input.frames = &t.frames;
  input.source_frames = &t.source_frames;
  input.template_vertices = &template_vertices;
  input.surface_rotations = surface_rotations;
  input.description = t.description;
  Progress progress("animate", static_cast<int64_t>(t.frames.size()));
  const auto on_frame = [&](size_t i, const GuidedDeformation::FrameSummary& fs) {
    spdlog::debug("frame {}: {}", t.source_frames[i], fs.BriefReport());
    progress.Advance();
  };
  if (!AnimateSequence(input, gd, outputs, report, on_frame, &error)) Fail(error);
}

void RunAnimate(const AnimateArgs& a) {
  CheckAnimateArgs(a);
  const std::unique_ptr<StagedFolder> staged = StageOutputFolder(a.out);
  std::string error;
  TriMesh scan = LoadScan(a);
  MovingTemplate t = !a.template_seq.empty() ? LoadTemplateSequence(a)
                     : !a.bvh.empty()        ? LoadBvh(a, &scan)
                                             : LoadTrc(a, &scan);
  AlignTemplateToScan(a, scan, &t);
  const std::vector<MarkerPair> markers = ChooseMarkers(a, scan, t);
  if (!ValidateMarkers(markers, static_cast<int>(t.rest.rows()), static_cast<int>(scan.V.rows()),
                       &error))
    Fail((a.markers.empty() ? std::string("default markers") : a.markers) + ": " + error);
  const int K = static_cast<int>(markers.size());
  std::vector<int> scan_markers;
  Eigen::VectorXd weights(K);
  Eigen::MatrixX3d template_ref(K, 3);
  for (int k = 0; k < K; ++k) {
    scan_markers.push_back(markers[k].scan_vertex);
    weights[k] = markers[k].weight;
    template_ref.row(k) = t.rest.row(markers[k].template_vertex);
  }
  GuidedDeformation::Options options = DeformationOptions(a);
  const std::vector<int> regions = RotationRegions(a, scan, t, markers);
  if (!regions.empty()) options.rotation_regions = &regions;
  TemplateMarkerRotations surface_rotations;
  const bool use_surface = PrecomputeSurfaceRotations(a, t, markers, &surface_rotations);
  const std::string basis_key = HarmonicBasisKey(scan.V, scan.F, scan_markers, regions);
  Eigen::MatrixXd stored_basis;
  if (!a.load_precompute.empty()) {
    if (!ReadStoredHarmonicBasis(a.load_precompute, basis_key, &stored_basis, &error)) Fail(error);
    options.given_harmonic_basis = &stored_basis;
  }
  GuidedDeformation gd;
  GuidedDeformation::PrecomputeSummary ps;
  if (!gd.Precompute(scan.V, scan.F, scan_markers, weights, template_ref, options, &ps, &error))
    Fail(a.scan + ": " + error);
  spdlog::info("{}", ps.BriefReport());
  if (a.precompute_only) {
    if (!WriteStoredHarmonicBasis((fs::path(staged->path()) / "precompute.bin").string(), basis_key,
                                  gd.harmonic_basis(), &error))
      Fail(staged->InTermsOfTarget(error));
    CommitOutput(*staged);
    spdlog::info("animate: stored precompute ({} x {} harmonic basis) -> {}", gd.num_vertices(),
                 gd.num_markers(), a.out);
    return;
  }

  AnimationReport report;
  report.precompute_s = ps.total_s;
  report.scan = a.scan;
  report.motion = t.description;
  report.num_markers = K;
  report.preserve_volume = a.preserve_volume;
  std::vector<Eigen::MatrixX3d> outputs;
  AnimateFrames(t, markers, use_surface ? &surface_rotations : nullptr, &gd, &outputs, &report);
  report.fps = t.fps;

  // Outputs: the whole folder staged beside --out and swapped in at the end (apps/outputs.h).
  WriteAnimateOutputs(a, scan, t, outputs, report, *staged);
  CommitOutput(*staged);
  spdlog::info(
      "animate: {} frames, precompute {:.3f} s, median {:.2f} ms/frame, max |volume "
      "change| {:.2f}% (before correction {:.2f}%), {} flipped triangles ({} before the "
      "repair), {} re-referenced frames -> {}",
      report.frames, report.precompute_s, report.per_frame_ms, 100 * report.volume_change_max,
      100 * report.volume_change_max_before_correction, report.flipped_triangles,
      report.repaired_triangles, report.rereferenced_frames, a.out);
}

}  // namespace

void RegisterAnimateCommand(CLI::App& app) {
  auto args = std::make_shared<AnimateArgs>();
  CLI::App* cmd = app.add_subcommand("animate",
                                     "Drive a laser scan with a moving template "
                                     "(guided deformation, de Aguiar et al. 2007)");
  cmd->add_option("--scan", args->scan, "Scan mesh (PLY, OBJ, OFF, STL), metres")->required();
  cmd->add_option("--template-seq", args->template_seq, "Directory of NNNNNN.ply template frames");
  cmd->add_option("--template-skin", args->template_skin,
                  "Skinned template JSON sidecar (deform/skinned_mesh.h): its rest pose is the "
                  "reference and its skeleton gives the default markers");
  cmd->add_option("--bvh", args->bvh, "BVH motion (bones become a moving template)");
  cmd->add_option("--trc", args->trc, "TRC marker trajectories (a moving point-cloud template)");
  cmd->add_option("--markers", args->markers, "markers.json (default: automatic markers)");
  cmd->add_option("--frames", args->frames, "START:END[:STEP] (END exclusive) or N1,N2,...");
  cmd->add_option("--reference", args->reference, "Reference (rest) source frame of the template")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--fps", args->fps, "Frame rate for the glb timeline (default: from the input)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--preserve-volume", args->preserve_volume, "Keep the enclosed volume");
  cmd->add_flag("--no-repair", args->no_repair,
                "Keep fold-overs (flipped triangles) as the solve gives them");
  cmd->add_flag("--no-align", args->no_align, "Template already in the scan's frame");
  cmd->add_option("--scan-up", args->scan_up,
                  "The scan's up axis (+x, -x, +y, -y, +z, -z); default: from its anatomy, "
                  "which must not contradict a given axis");
  cmd->add_option("--scan-front", args->scan_front,
                  "The scan's front axis (the way the toes point); default: from its anatomy");
  cmd->add_option("--scan-units", args->scan_units,
                  "The scan's unit: m, dm, cm, mm, in (default: from its height)")
      ->check(CLI::IsMember({"m", "dm", "cm", "mm", "in"}));
  cmd->add_option(
         "--bvh-units", args->bvh_units,
         "The BVH's unit: m, cm, mm, in, cmu (inches/0.45) (default: from the skeleton's height)")
      ->check(CLI::IsMember({"m", "cm", "mm", "in", "cmu"}));
  cmd->add_option("--max-markers", args->max_markers,
                  "At most this many default markers (farthest-point subset; default 65)")
      ->check(CLI::Range(4, 100000));
  cmd->add_flag("--no-hand-markers", args->no_hand_markers,
                "No default markers on a skeleton's joints below the wrists (the hands ride with "
                "the forearms)");
  cmd->add_option(
         "--rigidity-rounds", args->rigidity_rounds,
         "Local rigidity rounds after each frame's solve, each about 1.5 times the cost of the "
         "rest of the frame (default 1 with --bvh, else 0)")
      ->check(CLI::Range(0, 20));
  cmd->add_flag("--no-bone-regions", args->no_bone_regions,
                "With --bvh: blend marker rotations over the whole scan (the paper's method) "
                "instead of turning the middle of each marked bone rigidly with its markers");
  cmd->add_option("--bone-region-margin", args->bone_region_margin,
                  "With --bvh: the rigid middle of a bone leaves this fraction of its length "
                  "free at each end (default 0.25)")
      ->check(CLI::Range(0.0, 0.49));
  cmd->add_flag("--mid-bone-markers", args->mid_bone_markers,
                "With --bvh: default markers in rings at mid-bone (partners along rays from the "
                "bone); the default, see --joint-markers");
  cmd->add_flag("--joint-markers", args->joint_markers,
                "With --bvh: default markers at the joints (the earlier layout) instead of in "
                "rings at mid-bone")
      ->excludes("--mid-bone-markers");
  cmd->add_flag(
      "--tree-rotations", args->tree_rotations,
      "Marker rotations from the markers' spanning tree even when the template has faces");
  cmd->add_flag("--no-rereference", args->no_rereference,
                "Never re-reference from the previous frame (each frame from the rest pose)");
  cmd->add_flag("--hands-from-scan", args->hands_from_scan,
                "Turn each BVH hand onto the scan's hand direction in the rest pose; the default, "
                "see --hands-from-bvh");
  cmd->add_flag("--hands-from-bvh", args->hands_from_bvh,
                "Keep each BVH hand's rest angle to the forearm instead of turning it onto the "
                "scan's hand")
      ->excludes("--hands-from-scan");
  cmd->add_flag(
      "--no-rest-fit", args->no_rest_fit,
      "Register the skeleton rigidly with one scale (no posing into the scan's rest pose)");
  cmd->add_flag("--largest-component", args->largest_component,
                "Animate only the scan's largest connected component (outputs hold its vertices)");
  cmd->add_flag("--precompute-only", args->precompute_only,
                "Write only OUT/precompute.bin (the harmonic basis, pipeline/stored_precompute.h) "
                "for chunks to load");
  cmd->add_option(
      "--load-precompute", args->load_precompute,
      "A precompute.bin of --precompute-only on the same scan and markers: use its harmonic basis");
  cmd->add_option("--out", args->out, "Output directory")->required();
  cmd->add_option("--format", args->format, "glb, pc2 or ply")
      ->check(CLI::IsMember({"glb", "pc2", "ply"}));
  cmd->callback([args] { RunAnimate(*args); });
}

}  // namespace mvcap
