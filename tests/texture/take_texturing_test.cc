// TextureTake on the performance fixture (testdata/performance, the template skinned to the
// ground-truth poses): frames coloured in parallel over frames give the same texture, bit for
// bit, whatever the thread count; a frame past the take's end is one error naming it.

#include "texture/take_texturing.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "calibration/rig.h"
#include "capture/take.h"
#include "deform/skinned_mesh.h"
#include "studio/fixture_poses.h"
#include "texture/atlas.h"
#include "texture/seam_metrics.h"
#include "texture/static_fusion.h"
#include "texture/texel_map.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
const fs::path kFixtures = MVCAP_TESTDATA_DIR;
constexpr int kFrames = 5;  // more frames than threads, and not a multiple of 2 or 3

struct Fixture {
  Rig rig;
  Take take;
  SkinnedMesh body;
  std::vector<Eigen::MatrixX3d> V;
  std::vector<int> frames;
  Atlas atlas;
  TexelMap map;
};

const Fixture& GetFixture() {
  static const Fixture* fixture = [] {
    auto* f = new Fixture;
    std::string error;
    if (!ReadRig((kFixtures / "rig.yaml").string(), &f->rig, &error) ||
        !ReadTake((kFixtures / "performance").string(), ReadTakeOptions(), &f->take, &error) ||
        !ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                         (kFixtures / "bodies" / "template.json").string(), &f->body, &error))
      throw std::runtime_error(error);
    std::vector<FixturePose> poses;
    if (!ReadFixturePoses((kFixtures / "performance_gt" / "poses.json").string(), &poses, &error))
      throw std::runtime_error(error);
    for (int k = 0; k < kFrames; ++k) {
      const FixturePose& p = poses.at(k * 7);  // spread over the walk
      f->frames.push_back(p.frame);
      f->V.push_back(SkinVertices(f->body, p.pose));
    }
    AtlasOptions ao;
    ao.size_texels = 256;
    std::vector<Eigen::Vector3d> centres;
    for (const Camera& c : f->rig.cameras) centres.push_back(c.CenterInWorld());
    const TriMesh first{f->V[0], f->body.mesh.F};
    f->atlas = BuildAtlas(
        first, ChartDirectionsFromCameras(centres, f->V[0].colwise().mean().transpose()), ao);
    f->map = BuildTexelMap(f->atlas, first.F.rows());
    return f;
  }();
  return *fixture;
}

TakeTexturingInput Input(const Fixture& fx) {
  TakeTexturingInput in;
  in.take = &fx.take;
  in.cameras = fx.rig.cameras;
  for (size_t c = 0; c < fx.rig.cameras.size(); ++c) in.take_camera.push_back(c);
  in.F = fx.body.mesh.F;
  in.frames = fx.frames;
  in.V = fx.V;
  in.map = &fx.map;
  in.atlas =
      &fx.atlas;  // seam levelling (on by default) is part of what must not depend on threads
  return in;
}

struct TexturedRun {
  TakeTexturingResult result;
  std::vector<std::vector<cv::Vec3b>> dynamic;
};

TexturedRun Texture(int threads, bool seam_levelling = true) {
  const Fixture& fx = GetFixture();
  TakeTexturingOptions o;
  o.threads = threads;
  o.seam_levelling = seam_levelling;
  o.dynamic = true;
  o.correction_frames = 3;
  TexturedRun run;
  std::string error;
  EXPECT_TRUE(TextureTake(
      Input(fx), o,
      [&](int, const std::vector<cv::Vec3b>& bgr, std::string*) {
        run.dynamic.push_back(bgr);
        return true;
      },
      &run.result, &error))
      << error;
  return run;
}

TEST(TextureTake, SameTextureBitForBitWhateverTheThreadCount) {
  const TexturedRun one = Texture(1);
  ASSERT_EQ(one.result.frames, kFrames);
  ASSERT_EQ(one.dynamic.size(), static_cast<size_t>(kFrames));
  EXPECT_GT(one.result.coverage, 0.9);
  for (int threads : {2, 3}) {
    const TexturedRun other = Texture(threads);
    ASSERT_EQ(other.dynamic.size(), one.dynamic.size());
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(other.result.corrections[k].gain, one.result.corrections[k].gain)
          << threads << " threads";
      EXPECT_EQ(other.result.corrections[k].offset, one.result.corrections[k].offset)
          << threads << " threads";
    }
    EXPECT_EQ(other.result.static_bgr, one.result.static_bgr) << threads << " threads";
    EXPECT_EQ(other.result.static_weight, one.result.static_weight) << threads << " threads";
    EXPECT_EQ(other.result.coverage, one.result.coverage) << threads << " threads";
    for (int k = 0; k < kFrames; ++k)
      EXPECT_EQ(other.dynamic[k], one.dynamic[k]) << "frame " << k << ", " << threads << " threads";
  }
}

/// The static texture's seam jump (grey levels) against the in-chart jump.
SeamJumps StaticSeams(const TakeTexturingResult& r) {
  const Fixture& fx = GetFixture();
  std::vector<cv::Vec3b> bgr(r.static_bgr.size());
  for (size_t i = 0; i < bgr.size(); ++i) bgr[i] = ToBgr8(r.static_bgr[i]);
  cv::Mat image;
  PaintAtlas(fx.map, BuildPaddingPlan(fx.map, 3.0), bgr, cv::Vec3b(128, 128, 128), &image);
  return MeasureSeams(fx.body.mesh.F, fx.atlas, image);
}

TEST(TextureTake, SeamLevellingLowersTheSeamJump) {
  const TexturedRun plain = Texture(2, /*seam_levelling=*/false), levelled = Texture(2);
  const SeamJumps before = StaticSeams(plain.result), after = StaticSeams(levelled.result);
  ASSERT_GT(before.seam_edges, 0);
  // The levelling must remove at least a third of the seams' excess over the in-chart jump
  // (on the demo's atlas it removes all of it: 0.95 -> 0.56 against 0.64 in-chart), while the
  // in-chart jump stays within 0.1 grey levels (the correction is smooth inside a chart).
  EXPECT_LT(after.seam_mean - after.in_chart_mean,
            (before.seam_mean - before.in_chart_mean) * 2.0 / 3.0)
      << "before " << before.seam_mean << " / " << before.in_chart_mean << ", after "
      << after.seam_mean << " / " << after.in_chart_mean << "; "
      << levelled.result.levelling.BriefReport();
  EXPECT_NEAR(after.in_chart_mean, before.in_chart_mean, 0.1);
  EXPECT_LT(levelled.result.levelling.seam_jump_after, levelled.result.levelling.seam_jump_before);
}

TEST(TextureTake, AFramePastTheTakesEndIsOneErrorNamingIt) {
  const Fixture& fx = GetFixture();
  TakeTexturingInput in = Input(fx);
  in.frames.back() = fx.take.frame_count + 3;
  TakeTexturingOptions o;
  o.colour_correction = false;
  TakeTexturingResult result;
  std::string error;
  EXPECT_FALSE(TextureTake(in, o, nullptr, &result, &error));
  EXPECT_NE(error.find("frame " + std::to_string(fx.take.frame_count)), std::string::npos) << error;
}

}  // namespace
}  // namespace mvcap
