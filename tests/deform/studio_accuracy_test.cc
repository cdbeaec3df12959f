// Guided deformation on the synthetic studio's bodies: the template body, moved by the
// ground-truth motion through its own skinning, drives the scan body through default markers;
// the result is compared with the scan skinned by the same motion (its ground truth).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numeric>

#include "deform/alignment.h"
#include "deform/guided_deformation.h"
#include "deform/laplacian.h"
#include "deform/markers.h"
#include "deform/mesh_io.h"
#include "deform/skinned_mesh.h"
#include "studio/body_generator.h"
#include "studio/motion.h"

namespace mvcap {
namespace {

struct Bodies {
  SkinnedMesh template_body, scan_body;
};

const Bodies& GetBodies() {
  static const Bodies bodies = [] {
    Bodies b;
    b.template_body = GenerateBody(BodyParams::Template());
    b.scan_body = GenerateBody(BodyParams::Scan());
    return b;
  }();
  return bodies;
}

std::vector<int> TemplateMarkers(const SkinnedMesh& body) {
  return DefaultTemplateMarkers(body.mesh.V, body.labels, body.skeleton.RestPositions(),
                                body.skeleton.parents);
}

// With MVCAP_DEFORM_EXPORT_DIR set, writes scan.ply, template.ply/json (skinned) and
// template_mesh/NNNNNN.ply (the template under the performance motion) there, to run
// `mvcap animate` by hand on the studio bodies.
TEST(StudioBodies, ExportForAnimateWhenAsked) {
  const char* dir = std::getenv("MVCAP_DEFORM_EXPORT_DIR");
  if (!dir) GTEST_SKIP() << "MVCAP_DEFORM_EXPORT_DIR not set";
  const Bodies& b = GetBodies();
  std::string error;
  const std::string out = dir;
  std::filesystem::create_directories(out + "/template_mesh");
  ASSERT_TRUE(WriteMesh(out + "/scan.ply", b.scan_body.mesh, &error)) << error;
  ASSERT_TRUE(
      WriteSkinnedMesh(out + "/template.ply", out + "/template.json", b.template_body, &error))
      << error;
  const std::vector<Pose> poses = PerformanceMotion(b.template_body.skeleton, 48, 25.0);
  for (size_t f = 0; f < poses.size(); ++f) {
    char name[64];
    std::snprintf(name, sizeof(name), "/template_mesh/%06zu.ply", f);
    ASSERT_TRUE(WriteMesh(
        out + name, {SkinVertices(b.template_body, poses[f]), b.template_body.mesh.F}, &error))
        << error;
  }
  ASSERT_TRUE(WriteMesh(out + "/template_mesh/rest.ply", b.template_body.mesh, &error)) << error;
}

TEST(StudioBodies, DefaultMarkersAreNearJointsAndDistinct) {
  const SkinnedMesh& body = GetBodies().template_body;
  const std::vector<int> markers = TemplateMarkers(body);
  EXPECT_GE(markers.size(), 35u);
  EXPECT_LE(markers.size(), 65u);
  std::vector<int> sorted = markers;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
}

TEST(StudioBodies, PcaAlignmentUndoesARotationOfTheScan) {
  const Bodies& b = GetBodies();
  // Turn the scan by a large rotation (a scanner's y-up frame, facing away) and shift it.
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.5 * M_PI, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Eigen::Vector3d t(3, -1, 0.5);
  const Eigen::MatrixX3d moved = (b.scan_body.mesh.V * R.transpose()).rowwise() + t.transpose();
  Similarity3d template_from_scan;
  PcaAlignmentSummary summary;
  std::string error;
  ASSERT_TRUE(PcaAlign(moved, b.template_body.mesh.V, {}, &template_from_scan, &summary, &error))
      << error;
  std::printf("[ info ] %s\n", summary.BriefReport().c_str());
  // The template_from_scan rotation should be close to R^T (the bodies are both upright and face
  // +y); PCA axes of two different builds differ by a few degrees.
  const Eigen::AngleAxisd residual(template_from_scan.R * R);
  EXPECT_LT(residual.angle() * 180 / M_PI, 10.0);
  EXPECT_NEAR(template_from_scan.scale, 1.0, 0.15);  // the scan is 5% taller and 8% wider
  // The front/back flip is the close call for a near-symmetric body: the check must still pick
  // the right candidate (the rotation test above), and strictly.
  EXPECT_LT(summary.rms_after_m, summary.rms_second_best_m);
}

// What drives the scan in these tests: the template's default markers, their proposed scan
// partners, the markers in the template's rest pose (K x 3) and the 48-frame performance.
struct StudioDrive {
  std::vector<int> tmarkers, smarkers;
  Eigen::MatrixX3d template_ref;
  std::vector<Pose> poses;
};

const StudioDrive& GetStudioDrive() {
  static const StudioDrive drive = [] {
    const Bodies& b = GetBodies();
    StudioDrive d;
    d.tmarkers = TemplateMarkers(b.template_body);
    d.template_ref = b.template_body.mesh.V(d.tmarkers, Eigen::all);
    d.smarkers = ProposeScanPartners(d.template_ref, b.scan_body.mesh.V);
    d.poses = PerformanceMotion(b.template_body.skeleton, 48, 25.0);
    return d;
  }();
  return drive;
}

TEST(StudioBodies, GroundTruthMotionDrivesScanAccurately) {
  const Bodies& b = GetBodies();
  const SkinnedMesh& tb = b.template_body;
  const SkinnedMesh& sb = b.scan_body;
  const StudioDrive& drive = GetStudioDrive();
  const std::vector<int>& tmarkers = drive.tmarkers;
  const std::vector<int>& smarkers = drive.smarkers;
  const Eigen::MatrixX3d& template_ref = drive.template_ref;
  const std::vector<Pose>& poses = drive.poses;
  const double height = sb.mesh.V.col(2).maxCoeff() - sb.mesh.V.col(2).minCoeff();
  for (bool preserve : {false, true}) {
    GuidedDeformation::Options options;
    options.preserve_volume = preserve;
    if (std::getenv("NOREREF")) options.rereference = false;
    GuidedDeformation gd;
    GuidedDeformation::PrecomputeSummary ps;
    std::string error;
    ASSERT_TRUE(
        gd.Precompute(sb.mesh.V, sb.mesh.F, smarkers, {}, template_ref, options, &ps, &error))
        << error;
    if (!preserve) std::printf("[ info ] %s\n", ps.BriefReport().c_str());
    double worst_mean = 0, sum_mean = 0, worst_volume = 0, worst_volume_before = 0;
    double worst_discrepancy = 0;
    int flipped = 0, repaired = 0;
    for (size_t f = 0; f < poses.size(); ++f) {
      const Eigen::MatrixX3d T = SkinVertices(tb, poses[f]);
      const Eigen::MatrixX3d markers_t = T(tmarkers, Eigen::all);
      Eigen::MatrixX3d V;
      GuidedDeformation::FrameSummary fs;
      ASSERT_TRUE(gd.Solve(markers_t, &V, &fs, &error)) << error;
      const Eigen::MatrixX3d truth = SkinVertices(sb, poses[f]);
      const double mean = (V - truth).rowwise().norm().mean();
      worst_mean = std::max(worst_mean, mean);
      sum_mean += mean;
      worst_volume = std::max(worst_volume, std::abs(fs.volume_change));
      worst_volume_before =
          std::max(worst_volume_before, std::abs(fs.volume_change_before_correction));
      // How far the driving template markers are from the scan's truth at the partner
      // vertices (their rest distance removed): the part of the error no marker-driven method
      // can remove, since the two bodies' skeletons differ.
      double discrepancy = 0;
      for (size_t k = 0; k < tmarkers.size(); ++k)
        discrepancy += std::max(0.0, (T.row(tmarkers[k]) - truth.row(smarkers[k])).norm() -
                                         (template_ref.row(k) - sb.mesh.V.row(smarkers[k])).norm());
      discrepancy /= static_cast<double>(tmarkers.size());
      worst_discrepancy = std::max(worst_discrepancy, discrepancy);
      flipped += fs.flipped_triangles;
      repaired += fs.repaired_triangles;
      if (std::getenv("MVCAP_TEST_VERBOSE")) {
        std::printf("frame %zu: mean %.4f m, template markers off the truth by %.4f m, %s\n", f,
                    mean, discrepancy, fs.BriefReport().c_str());
        std::vector<double> sum(sb.skeleton.names.size(), 0.0);
        std::vector<int> count(sb.skeleton.names.size(), 0);
        for (Eigen::Index i = 0; i < V.rows(); ++i) {
          sum[sb.labels[i]] += (V.row(i) - truth.row(i)).norm();
          ++count[sb.labels[i]];
        }
        for (size_t j = 0; j < sum.size(); ++j)
          if (count[j] && sum[j] / count[j] > 0.03)
            std::printf("    %s: %.4f m over %d vertices\n", sb.skeleton.names[j].c_str(),
                        sum[j] / count[j], count[j]);
      }
    }
    std::printf(
        "[ info ] preserve_volume=%d: mean vertex error %.2f%% of height (worst frame "
        "%.2f%%; the template markers themselves are up to %.2f%% off the truth), max "
        "|volume change| %.2f%% (before correction %.2f%%), fold-overs %d after the "
        "repair (%d before), %zu markers\n",
        preserve, 100 * sum_mean / poses.size() / height, 100 * worst_mean / height,
        100 * worst_discrepancy / height, 100 * worst_volume, 100 * worst_volume_before, flipped,
        repaired, tmarkers.size());
    // The accuracy targets: mean vertex distance (over vertices and frames) <= 1.5% of height.
    // The worst single frame (the kick with the arm raised) is reported, and bounded loosely:
    // in it the template's markers are themselves about 2% of the height away from where the
    // scan's truth puts their partners (the scan's longer bones under the same joint angles).
    EXPECT_LE(sum_mean / poses.size(), 0.015 * height);
    EXPECT_LE(worst_mean, 0.04 * height);
    // The target is no flipped triangles. Measured over 48 x 30k triangle-frames: 0
    // fold-overs after the repair, 26-27 found before it (knee, ankle and elbow creases). The
    // count is sensitive to re-referencing (a crease carried into the reference comes back in
    // every later frame: 1-4 were left with a 150-200 degree threshold), so it is bounded at
    // 1e-5 of the triangle-frames (14), and the repair must remove most of what it found.
    EXPECT_LE(flipped, 1e-5 * poses.size() * sb.mesh.F.rows());
    EXPECT_LE(flipped, repaired / 4);
    if (preserve) {
      EXPECT_LE(worst_volume, 0.03);
    }
  }
}

// The studio performance (48 frames) solved by one configuration, frames in `order`.
std::vector<Eigen::MatrixX3d> SolveStudioSequence(const GuidedDeformation::Options& options,
                                                  const std::vector<int>& order,
                                                  double* max_correction_m = nullptr) {
  const Bodies& b = GetBodies();
  const SkinnedMesh& tb = b.template_body;
  const SkinnedMesh& sb = b.scan_body;
  const StudioDrive& drive = GetStudioDrive();
  const std::vector<int>& tmarkers = drive.tmarkers;
  const std::vector<int>& smarkers = drive.smarkers;
  const Eigen::MatrixX3d& template_ref = drive.template_ref;
  const std::vector<Pose>& poses = drive.poses;
  GuidedDeformation gd;
  std::string error;
  std::vector<Eigen::MatrixX3d> out;
  if (!gd.Precompute(sb.mesh.V, sb.mesh.F, smarkers, {}, template_ref, options, nullptr, &error)) {
    ADD_FAILURE() << error;
    return out;
  }
  if (max_correction_m) *max_correction_m = 0;
  for (int f : order) {
    const Eigen::MatrixX3d T = SkinVertices(tb, poses[f]);
    const Eigen::MatrixX3d markers_t = T(tmarkers, Eigen::all);
    Eigen::MatrixX3d V;
    GuidedDeformation::FrameSummary fs;
    if (!gd.Solve(markers_t, &V, &fs, &error)) {
      ADD_FAILURE() << error;
      return out;
    }
    if (max_correction_m) *max_correction_m = std::max(*max_correction_m, fs.correction_max_m);
    out.push_back(V);
  }
  return out;
}

// Largest and RMS vertex distance between two solved sequences, m.
void Difference(const std::vector<Eigen::MatrixX3d>& a, const std::vector<Eigen::MatrixX3d>& b,
                double* max_m, double* rms_m) {
  double worst = 0, sum2 = 0;
  long count = 0;
  for (size_t f = 0; f < a.size() && f < b.size(); ++f) {
    const Eigen::VectorXd d = (a[f] - b[f]).rowwise().norm();
    worst = std::max(worst, d.maxCoeff());
    sum2 += d.squaredNorm();
    count += d.size();
  }
  *max_m = worst;
  *rms_m = std::sqrt(sum2 / std::max(count, 1L));
}

// Mixed precision (a float factor correcting a rigidly moved predictor) against the double
// solve on the studio performance, with frames in order and shuffled (a predictor from an
// unrelated frame). The flip repair is off: it is a threshold on triangle orientation, where a
// rounding difference can decide whether a borderline triangle is repaired, and this compares
// the solve.
TEST(GuidedDeformation, MixedPrecisionMatchesDouble) {
  std::vector<int> in_order(48), shuffled(48);
  std::iota(in_order.begin(), in_order.end(), 0);
  for (int i = 0; i < 48; ++i) shuffled[i] = (i * 29) % 48;  // 29 is prime to 48: a permutation
  GuidedDeformation::Options base;
  base.repair_flips = false;
  base.compute_metrics = false;
  base.mixed_precision = true;
  GuidedDeformation::Options dbl = base, mixed = base, refined = base, plain = base;
  GuidedDeformation::Options single = base;  // never more than one float solve per frame
  dbl.mixed_precision = false;
  refined.refinement_steps = 1;
  single.refine_above_m = 1e9;
  GuidedDeformation::Options harmonic = single;  // the harmonic predictor, one float solve
  harmonic.harmonic_predictor = true;
  plain.mixed_precision = false;
  plain.solver.single_precision_solve = true;  // the float factor solving for X itself
  // The tolerance: 10 um, 1% of the 1 mm scan noise the method is meant for; the float part's
  // error is a fraction of the correction (cond * 6e-8), measured well below this.
  constexpr double kTolerance = 10e-6;
  for (const std::vector<int>* order : {&in_order, &shuffled}) {
    const char* name = order == &in_order ? "in order" : "shuffled";
    const std::vector<Eigen::MatrixX3d> ref = SolveStudioSequence(dbl, *order);
    double correction = 0, refined_correction = 0;
    const std::vector<Eigen::MatrixX3d> mix = SolveStudioSequence(mixed, *order, &correction);
    const std::vector<Eigen::MatrixX3d> ref1 =
        SolveStudioSequence(refined, *order, &refined_correction);
    const std::vector<Eigen::MatrixX3d> one = SolveStudioSequence(single, *order);
    double harmonic_correction = 0;
    const std::vector<Eigen::MatrixX3d> hp =
        SolveStudioSequence(harmonic, *order, &harmonic_correction);
    const std::vector<Eigen::MatrixX3d> flt = SolveStudioSequence(plain, *order);
    ASSERT_EQ(mix.size(), order->size());
    double max_m, rms_m, refined_max_m, refined_rms_m, one_max_m, one_rms_m, plain_max_m,
        plain_rms_m, hp_max_m, hp_rms_m;
    Difference(hp, ref, &hp_max_m, &hp_rms_m);
    Difference(mix, ref, &max_m, &rms_m);
    Difference(ref1, ref, &refined_max_m, &refined_rms_m);
    Difference(one, ref, &one_max_m, &one_rms_m);
    Difference(flt, ref, &plain_max_m, &plain_rms_m);
    std::printf(
        "[ info ] %s: mixed - double max %.3g m, rms %.3g m (largest correction %.3g m); one "
        "float solve per frame: max %.3g m, rms %.3g m; one refinement step: max %.3g m, rms "
        "%.3g m; harmonic predictor, one float solve: max %.3g m, rms %.3g m (largest correction "
        "%.3g m); plain float factor: max %.3g m, rms %.3g m\n",
        name, max_m, rms_m, correction, one_max_m, one_rms_m, refined_max_m, refined_rms_m,
        hp_max_m, hp_rms_m, harmonic_correction, plain_max_m, plain_rms_m);
    EXPECT_LT(max_m, kTolerance) << name;
    EXPECT_LT(one_max_m, kTolerance) << name;
    EXPECT_LT(refined_max_m, kTolerance) << name;
    EXPECT_LT(hp_max_m, kTolerance) << name;
  }
}

}  // namespace
}  // namespace mvcap
