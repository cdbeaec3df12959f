#include "deform/animate_sequence.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <limits>

#include "deform/largest_component.h"
#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

constexpr int kSegments = 16, kRings = 31;
constexpr double kLength = 0.6, kRadius = 0.05;

struct Sequence {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  std::vector<int> markers;
  std::vector<Eigen::MatrixX3d> frames;  // the scan's own vertices as the template
  std::vector<int> source_frames;
};

// A cylinder whose far half turns about the z axis through its middle by 10 degrees more each
// frame: the template is the scan itself, its markers on 5 rings.
Sequence MakeSequence(int num_frames) {
  Sequence s;
  testing::MakeCylinder(kLength, kRadius, kRings, kSegments, &s.V, &s.F);
  s.markers = testing::RingMarkers(kSegments, {0, 8, 15, 22, 30}, 4);
  for (int f = 0; f < num_frames; ++f) {
    Eigen::MatrixX3d P(s.V.rows(), 3);
    for (Eigen::Index i = 0; i < s.V.rows(); ++i)
      P.row(i) =
          testing::BendAboutElbow(s.V.row(i).transpose(), 0.5 * kLength, 10.0 * f * M_PI / 180)
              .transpose();
    s.frames.push_back(P);
    s.source_frames.push_back(100 + 5 * f);
  }
  return s;
}

// The relaxation autotuning is off: it keeps whichever of two factors solves faster, timed, so
// two precomputes on a busy machine may keep different factors (solutions 1e-14 apart), and
// the tests below compare solutions of one factor bit for bit.
GuidedDeformation Precomputed(const Sequence& s) {
  Eigen::MatrixX3d ref(static_cast<Eigen::Index>(s.markers.size()), 3);
  for (size_t k = 0; k < s.markers.size(); ++k) ref.row(k) = s.V.row(s.markers[k]);
  GuidedDeformation::Options options;
  options.solver.autotune_relaxation = false;
  GuidedDeformation gd;
  std::string error;
  EXPECT_TRUE(gd.Precompute(s.V, s.F, s.markers, {}, ref, options, nullptr, &error)) << error;
  return gd;
}

TEST(AnimateSequence, EqualsSolvingEachFrameAndFillsTheReport) {
  const Sequence s = MakeSequence(4);
  GuidedDeformation by_hand = Precomputed(s), looped = Precomputed(s);
  std::vector<Eigen::MatrixX3d> expected;
  std::string error;
  for (const Eigen::MatrixX3d& frame : s.frames) {
    Eigen::MatrixX3d T(static_cast<Eigen::Index>(s.markers.size()), 3), V;
    for (size_t k = 0; k < s.markers.size(); ++k) T.row(k) = frame.row(s.markers[k]);
    ASSERT_TRUE(by_hand.Solve(T, &V, nullptr, &error)) << error;
    expected.push_back(V);
  }
  AnimateSequenceInput input;
  input.frames = &s.frames;
  input.source_frames = &s.source_frames;
  input.template_vertices = &s.markers;
  input.description = "bend";
  std::vector<Eigen::MatrixX3d> outputs;
  AnimationReport report;
  size_t calls = 0;
  ASSERT_TRUE(AnimateSequence(
      input, &looped, &outputs, &report,
      [&](size_t i, const GuidedDeformation::FrameSummary& fs) {
        EXPECT_EQ(i, calls++);
        EXPECT_TRUE(fs.success);
      },
      &error))
      << error;
  ASSERT_EQ(outputs.size(), expected.size());
  for (size_t f = 0; f < outputs.size(); ++f)
    EXPECT_EQ((outputs[f] - expected[f]).cwiseAbs().maxCoeff(), 0.0) << "frame " << f;
  EXPECT_EQ(calls, s.frames.size());
  EXPECT_EQ(report.frames, 4);
  EXPECT_EQ(report.source_frames, s.source_frames);
  ASSERT_EQ(report.volume_change.size(), 4u);
  EXPECT_NEAR(report.volume_change[0], 0.0, 1e-9);  // frame 0 is the reference pose
  EXPECT_GT(report.per_frame_ms, 0.0);
}

TEST(AnimateSequence, NamesTheSourceFrameOfAMissingMarker) {
  Sequence s = MakeSequence(3);
  s.frames[2].row(s.markers[5]).setConstant(std::numeric_limits<double>::quiet_NaN());
  GuidedDeformation gd = Precomputed(s);
  AnimateSequenceInput input;
  input.frames = &s.frames;
  input.source_frames = &s.source_frames;
  input.template_vertices = &s.markers;
  input.description = "take.trc";
  std::vector<Eigen::MatrixX3d> outputs;
  AnimationReport report;
  std::string error;
  EXPECT_FALSE(AnimateSequence(input, &gd, &outputs, &report, {}, &error));
  EXPECT_EQ(error, "take.trc: frame 110: marker 5 (template point " + std::to_string(s.markers[5]) +
                       ") is missing");
  EXPECT_EQ(outputs.size(), 2u);
}

TEST(LargestComponent, KeepsTheBiggestComponentRenumberedInOrder) {
  Eigen::MatrixX3d small_V, big_V;
  Eigen::MatrixX3i small_F, big_F;
  testing::MakeIcosphere(0.1, 1, &small_V, &small_F);
  testing::MakeIcosphere(0.1, 2, &big_V, &big_F);
  // The small sphere first, so the kept vertices must be renumbered from 0.
  const Eigen::MatrixX3d big_moved = big_V.rowwise() + Eigen::RowVector3d(1, 0, 0);
  TriMesh both;
  both.V.resize(small_V.rows() + big_V.rows(), 3);
  both.V << small_V, big_moved;
  both.F.resize(small_F.rows() + big_F.rows(), 3);
  both.F << small_F, (big_F.array() + static_cast<int>(small_V.rows())).matrix();
  int count = 0;
  const TriMesh kept = LargestComponent(both, &count);
  EXPECT_EQ(count, 2);
  ASSERT_EQ(kept.V.rows(), big_V.rows());
  ASSERT_EQ(kept.F.rows(), big_F.rows());
  EXPECT_EQ(kept.V, big_moved);
  EXPECT_EQ(kept.F, big_F);
}

}  // namespace
}  // namespace mvcap
