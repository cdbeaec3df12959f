// Pipeline files, content hashes, manifests, stage plans and chunk merges, on small files made
// here (no stage runs).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "deform/guided_deformation.h"
#include "deform/mesh_io.h"
#include "pipeline/chunk_merge.h"
#include "pipeline/content_hash.h"
#include "pipeline/manifest.h"
#include "pipeline/pipeline_spec.h"
#include "pipeline/stage_plan.h"
#include "pipeline/stored_precompute.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("mvcap_pipeline_units_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

/// A closed latitude-longitude sphere of radius 1 m: two poles and rings-1 rings of `segments`.
void LatLongSphere(int rings, int segments, Eigen::MatrixX3d* V, Eigen::MatrixX3i* F) {
  const int n = 2 + (rings - 1) * segments;
  V->resize(n, 3);
  V->row(0) << 0, 0, 1;
  V->row(n - 1) << 0, 0, -1;
  auto at = [&](int ring, int s) { return 1 + (ring - 1) * segments + (s % segments); };
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double theta = M_PI * r / rings, phi = 2 * M_PI * s / segments;
      V->row(at(r, s)) << std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
          std::cos(theta);
    }
  std::vector<Eigen::Vector3i> faces;
  for (int s = 0; s < segments; ++s) {
    faces.emplace_back(0, at(1, s), at(1, s + 1));
    faces.emplace_back(n - 1, at(rings - 1, s + 1), at(rings - 1, s));
    for (int r = 1; r + 1 < rings; ++r) {
      faces.emplace_back(at(r, s), at(r + 1, s), at(r + 1, s + 1));
      faces.emplace_back(at(r, s), at(r + 1, s + 1), at(r, s + 1));
    }
  }
  F->resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    F->row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
}

TEST(StoredPrecompute, ALoadedBasisDeformsAsTheFreshPrecomputeAndBadFilesAreRefused) {
  const fs::path dir = TempDir("stored_precompute");
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  LatLongSphere(10, 14, &V, &F);
  const std::vector<int> markers = {0,
                                    static_cast<int>(V.rows()) - 1,
                                    1 + 4 * 14,
                                    1 + 4 * 14 + 4,
                                    1 + 4 * 14 + 7,
                                    1 + 4 * 14 + 11};
  const int K = static_cast<int>(markers.size());
  Eigen::MatrixX3d reference(K, 3), moved(K, 3);
  for (int k = 0; k < K; ++k) reference.row(k) = V.row(markers[k]);
  // A frame: the markers turned 20 degrees about z and the top pulled up 0.1 m.
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(20 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int k = 0; k < K; ++k) moved.row(k) = (turn * reference.row(k).transpose()).transpose();
  moved(0, 2) += 0.1;
  GuidedDeformation::Options options;
  std::string error;
  GuidedDeformation fresh;
  ASSERT_TRUE(fresh.Precompute(V, F, markers, {}, reference, options, nullptr, &error)) << error;
  const std::string key = HarmonicBasisKey(V, F, markers);
  const std::string path = (dir / "precompute.bin").string();
  ASSERT_TRUE(WriteStoredHarmonicBasis(path, key, fresh.harmonic_basis(), &error)) << error;

  Eigen::MatrixXd basis;
  ASSERT_TRUE(ReadStoredHarmonicBasis(path, key, &basis, &error)) << error;
  EXPECT_EQ(basis, fresh.harmonic_basis()) << "the basis is stored bit for bit";
  GuidedDeformation loaded;
  options.given_harmonic_basis = &basis;
  GuidedDeformation::PrecomputeSummary summary;
  ASSERT_TRUE(loaded.Precompute(V, F, markers, {}, reference, options, &summary, &error)) << error;
  EXPECT_EQ(summary.harmonic_factor_nonzeros, 0) << "the harmonic system was not factored";
  Eigen::MatrixX3d from_fresh, from_loaded;
  ASSERT_TRUE(fresh.Solve(moved, &from_fresh, nullptr, &error)) << error;
  ASSERT_TRUE(loaded.Solve(moved, &from_loaded, nullptr, &error)) << error;
  // The same basis and the same position system: only the factorization's rounding may differ.
  constexpr double kChunkTolerance = 1e-9;  // m, the bound of chunked against one-piece animate
  EXPECT_LE((from_fresh - from_loaded).cwiseAbs().maxCoeff(), kChunkTolerance);
  EXPECT_GT((from_fresh - V).cwiseAbs().maxCoeff(), 0.05) << "the frame moved the scan";

  // Stale: another marker set (and so another basis) has another key.
  std::vector<int> other = markers;
  other[2] += 1;
  EXPECT_FALSE(ReadStoredHarmonicBasis(path, HarmonicBasisKey(V, F, other), &basis, &error));
  EXPECT_NE(error.find("stale"), std::string::npos) << error;
  Eigen::MatrixX3d shifted = V;
  shifted(5, 0) += 1e-6;
  EXPECT_NE(HarmonicBasisKey(shifted, F, markers), key);
  // Foreign: not this format.
  WriteText(dir / "foreign.bin", "ply\nformat ascii 1.0\n");
  EXPECT_FALSE(ReadStoredHarmonicBasis((dir / "foreign.bin").string(), key, &basis, &error));
  EXPECT_NE(error.find("not an mvcap stored precompute"), std::string::npos) << error;
  // Corrupted: one byte of the basis changed; truncated: the last kilobyte cut.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  std::string corrupted = bytes;
  corrupted[200] ^= 0x10;
  std::ofstream(dir / "corrupted.bin", std::ios::binary) << corrupted;
  EXPECT_FALSE(ReadStoredHarmonicBasis((dir / "corrupted.bin").string(), key, &basis, &error));
  EXPECT_NE(error.find("corrupted"), std::string::npos) << error;
  std::ofstream(dir / "truncated.bin", std::ios::binary) << bytes.substr(0, bytes.size() - 1024);
  EXPECT_FALSE(ReadStoredHarmonicBasis((dir / "truncated.bin").string(), key, &basis, &error));
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  EXPECT_EQ(std::count(error.begin(), error.end(), '\n'), 0) << "one line";
  fs::remove_all(dir);
}

TEST(Sha256, MatchesTheStandardTestVectors) {
  // FIPS 180-4 examples: "abc" and the 448-bit message (two blocks after padding).
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(HashTree, ChangesWithContentAndSkipsHiddenFiles) {
  const fs::path dir = TempDir("tree");
  WriteText(dir / "a.txt", "one");
  WriteText(dir / "sub" / "b.txt", "two");
  std::vector<HashedFile> files;
  std::string error;
  ASSERT_TRUE(HashTree(dir.string(), &files, &error)) << error;
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[1].path, "sub/b.txt");
  const std::string before = DigestOf(files);
  WriteText(dir / ".staging" / "partial.txt", "half written");
  ASSERT_TRUE(HashTree(dir.string(), &files, &error));
  EXPECT_EQ(DigestOf(files), before) << "hidden staging files must not count";
  WriteText(dir / "sub" / "b.txt", "tw0");
  ASSERT_TRUE(HashTree(dir.string(), &files, &error));
  EXPECT_NE(DigestOf(files), before);
  EXPECT_FALSE(HashTree((dir / "absent").string(), &files, &error));
  EXPECT_NE(error.find("absent"), std::string::npos);
}

TEST(PipelineFile, TakesOverrideTheDefaultsAndPathsResolveAgainstTheFile) {
  const fs::path dir = TempDir("spec");
  WriteText(dir / "p.yaml",
            "out: runs\ntake: data/perf\nrig: data/rig.yaml\nscan: data/scan.ply\nframes: 6\n"
            "stages: [track, animate]\n"
            "track: { chunk_frames: 3, options: { no-overlays: \"\", failure-iou: 0.5 } }\n"
            "takes:\n  - { name: a }\n  - { name: b, frames: 4, track: { options: { failure-iou: "
            "0.25, no-backward-pass: \"\" } } }\n");
  std::vector<TakeSpec> takes;
  std::string error;
  ASSERT_TRUE(ReadPipelineFile((dir / "p.yaml").string(), &takes, &error)) << error;
  ASSERT_EQ(takes.size(), 2u);
  EXPECT_EQ(takes[0].out_dir, (dir / "runs" / "a").string());
  EXPECT_EQ(takes[0].Input("take"), (dir / "data" / "perf").string());
  ASSERT_EQ(takes[0].stages.size(), 2u);
  EXPECT_EQ(takes[0].stages[0].chunk_frames, 3);
  const StageSpec* b_track = takes[1].Stage("track");
  ASSERT_NE(b_track, nullptr);
  EXPECT_EQ(takes[1].frames, 4);
  ASSERT_EQ(b_track->options.size(), 3u);
  EXPECT_EQ(b_track->options[1].second, "0.25");
  EXPECT_TRUE(b_track->Has("no-backward-pass"));
  EXPECT_FALSE(takes[0].Stage("track")->Has("no-backward-pass"));
  EXPECT_EQ(takes[1].Stage("texture"), nullptr);
  // JSON round trip (the batch plan).
  const TakeSpec back = TakeSpecFromJson(TakeSpecToJson(takes[1]));
  EXPECT_EQ(TakeSpecToJson(back), TakeSpecToJson(takes[1]));
}

// An indented first map followed by a '-' line at column 0 made OpenCV 4.6's YAML parser loop
// forever; the pipeline file's own line is named (the "%YAML" header it is given is not counted).
TEST(PipelineFile, YamlThatHangsOpenCvIsRefusedNamingTheLine) {
  const fs::path dir = TempDir("hang");
  std::vector<TakeSpec> takes;
  std::string error;
  WriteText(dir / "hang.yaml", "# pipeline\n out: o\n--~-\n");
  EXPECT_FALSE(ReadPipelineFile((dir / "hang.yaml").string(), &takes, &error));
  EXPECT_NE(error.find("hang.yaml:2: "), std::string::npos) << error;
}

TEST(PipelineFile, RejectsUnknownStagesAndMissingInputsWithOneLine) {
  const fs::path dir = TempDir("bad");
  std::vector<TakeSpec> takes;
  std::string error;
  WriteText(dir / "stage.yaml", "out: o\ntake: t\nrig: r\nstages: [track, dance]\n");
  EXPECT_FALSE(ReadPipelineFile((dir / "stage.yaml").string(), &takes, &error));
  EXPECT_NE(error.find("dance"), std::string::npos) << error;
  WriteText(dir / "scan.yaml", "out: o\ntake: t\nrig: r\nstages: [track, animate]\n");
  EXPECT_FALSE(ReadPipelineFile((dir / "scan.yaml").string(), &takes, &error));
  EXPECT_NE(error.find("scan"), std::string::npos) << error;
  WriteText(dir / "broken.yaml", "out: [unclosed\n");
  EXPECT_FALSE(ReadPipelineFile((dir / "broken.yaml").string(), &takes, &error));
  EXPECT_NE(error.find("broken.yaml"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

TEST(StagePlan, ChunksCoverTheRangeOnceAndTrackChunksOverlap) {
  const fs::path dir = TempDir("plan");
  WriteText(dir / "take" / "take.json", R"({"format": "mvcap-take", "frame_count": 10})");
  TakeSpec take;
  take.name = "t";
  take.out_dir = (dir / "out").string();
  take.inputs = {{"take", (dir / "take").string()}, {"rig", "r"}, {"scan", "s"}};
  take.first_frame = 1;
  take.stages = {StageSpec{"track", {}, 4, 2}, StageSpec{"animate", {}, 3, 4},
                 StageSpec{"texture", {}}};
  std::vector<StagePlan> plans;
  std::string error;
  ASSERT_TRUE(PlanTake(take, &plans, &error)) << error;
  // track, the stored precompute of the chunked animate, animate, texture.
  ASSERT_EQ(plans.size(), 4u);
  EXPECT_EQ(plans[1].stage, kAnimatePrecomputeStage);
  ASSERT_EQ(plans[1].chunks.size(), 1u);
  EXPECT_EQ(plans[1].chunks[0].first, 1) << "the frames of animate's chunk 0";
  EXPECT_EQ(plans[1].chunks[0].end, 4);
  EXPECT_EQ(PipelineStageOf(plans[1].stage), "animate");
  EXPECT_EQ(plans[2].upstream, (std::vector<std::string>{"track", kAnimatePrecomputeStage}));
  plans.erase(plans.begin() + 1);
  for (const StagePlan& p : plans) {
    int next = 1;
    for (const ChunkRange& c : p.chunks) {
      EXPECT_EQ(c.own_first, next) << p.stage;
      EXPECT_EQ(c.first, c.own_first);
      next = c.own_end;
    }
    EXPECT_EQ(next, 10) << p.stage;
  }
  ASSERT_EQ(plans[0].chunks.size(), 3u);  // 1-5, 5-9, 9-10
  EXPECT_EQ(plans[0].chunks[0].end, 7);   // two frames of overlap
  EXPECT_EQ(plans[0].chunks[2].end, 10);
  EXPECT_TRUE(plans[0].chained_chunks);
  EXPECT_TRUE(plans[0].adapted_template);
  EXPECT_EQ(plans[0].PartDependencies(1), std::vector<int>{0});
  EXPECT_EQ(plans[0].PartDependencies(2), (std::vector<int>{0, 1}))
      << "continues chunk 1, body of chunk 0";
  EXPECT_EQ(plans[0].PartDependencies(kMergePart).size(), 3u);
  EXPECT_EQ(plans[1].chunks[0].end, plans[1].chunks[0].own_end) << "animate chunks do not overlap";
  EXPECT_FALSE(plans[2].chunked());
  take.inputs["take"] = (dir / "missing").string();
  EXPECT_FALSE(PlanTake(take, &plans, &error));
  EXPECT_NE(error.find("take.json"), std::string::npos);
}

TEST(Manifest, RoundTripsAndDetectsMissingOutputs) {
  const fs::path dir = TempDir("manifest");
  WriteText(dir / "out" / "x.txt", "payload");
  StageManifest m;
  m.stage = "track";
  m.part = "track.chunk000";
  m.key = {{"command", {"track", "--take", "t"}}};
  m.key_digest = KeyDigest(m.key);
  std::string error;
  ASSERT_TRUE(HashTree((dir / "out").string(), &m.outputs, &error));
  m.outputs_digest = DigestOf(m.outputs);
  ASSERT_TRUE(WriteManifest((dir / "m.json").string(), m, &error)) << error;
  StageManifest back;
  ASSERT_TRUE(ReadManifest((dir / "m.json").string(), &back, &error)) << error;
  EXPECT_EQ(back.key_digest, m.key_digest);
  EXPECT_EQ(back.outputs_digest, m.outputs_digest);
  std::string why;
  EXPECT_TRUE(OutputsPresent(back, (dir / "out").string(), &why)) << why;
  WriteText(dir / "out" / "x.txt", "payload, then more");
  EXPECT_FALSE(OutputsPresent(back, (dir / "out").string(), &why));
  EXPECT_NE(why.find("x.txt"), std::string::npos);
  WriteText(dir / "bad.json", "{\"format\": \"something else\"}");
  EXPECT_FALSE(ReadManifest((dir / "bad.json").string(), &back, &error));
}

/// A track chunk folder with one triangle per frame at x = `x`, joints at x, and a BVH.
void WriteTrackChunk(const fs::path& dir, int first, int end, double x) {
  fs::create_directories(dir / "template_mesh");
  std::ofstream joints(dir / "joints.csv");
  joints << "frame,joint,x,y,z\n";
  std::ofstream bvh(dir / "motion.bvh");
  bvh << "HIERARCHY\nROOT pelvis\n{\n}\nMOTION\nFrames: " << end - first << "\nFrame Time: 0.04\n";
  nlohmann::json report = {
      {"frames", end - first},
      {"reinitializations", 1.0},
      {"frame_indices", nlohmann::json::array()},
      {"timeline", {{"fps", 25.0}, {"first_frame", first}, {"frames", end - first}}}};
  for (int f = first; f < end; ++f) {
    TriMesh m;
    m.V.resize(3, 3);
    m.V << x, 0, 0, x, 1, 0, x, 0, 1;
    m.F.resize(1, 3);
    m.F << 0, 1, 2;
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    std::string error;
    ASSERT_TRUE(WriteMesh((dir / "template_mesh" / name).string(), m, &error)) << error;
    joints << f << ",pelvis," << x << ",0,1\n";
    bvh << x << " " << f << "\n";
    report["frame_indices"].push_back(f);
  }
  std::ofstream(dir / "report.json") << report.dump();
}

TEST(MergeTrackChunks, TakesEveryFrameOnceFromTheChunkThatOwnsIt) {
  const fs::path dir = TempDir("merge");
  // Frames 0-9 in chunks of 4 with 2 frames of overlap: [0,6) [4,10) own [0,4) [4,8) [8,10).
  const std::vector<ChunkRange> chunks = {{0, 6, 0, 4}, {4, 10, 4, 8}, {8, 10, 8, 10}};
  const std::vector<double> x = {0.0, 3.0, 9.0};
  std::vector<std::string> dirs;
  for (int k = 0; k < 3; ++k) {
    dirs.push_back((dir / ("c" + std::to_string(k))).string());
    WriteTrackChunk(dirs.back(), chunks[k].first, chunks[k].end, x[k]);
  }
  std::string error;
  ASSERT_TRUE(MergeTrackChunks(dirs, chunks, (dir / "out").string(), &error)) << error;
  // Copied, not recomputed: the owner's float32 coordinate exactly.
  for (int f = 0; f < 10; ++f) {
    const int owner = f < 4 ? 0 : f < 8 ? 1 : 2;
    const double expected = x[owner];
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    TriMesh m;
    ASSERT_TRUE(ReadMesh((dir / "out" / "template_mesh" / name).string(), &m, &error)) << error;
    EXPECT_EQ(m.V(0, 0), expected) << "frame " << f;
  }
  std::ifstream joints(dir / "out" / "joints.csv");
  std::string line;
  int rows = 0;
  std::getline(joints, line);
  while (std::getline(joints, line)) ++rows;
  EXPECT_EQ(rows, 10);
  std::ifstream bvh(dir / "out" / "motion.bvh");
  std::string text((std::istreambuf_iterator<char>(bvh)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Frames: 10\n"), std::string::npos);
  EXPECT_NE(text.find("\n3 4\n"), std::string::npos)
      << "frame 4 (chunk 0 tracked it too) from its owner, chunk 1";
  EXPECT_NE(text.find("\n9 8\n"), std::string::npos) << "frame 8 from its owner, chunk 2";
  EXPECT_EQ(text.find("\n0 4\n"), std::string::npos) << "frame 4 once";
  std::ifstream report_in(dir / "out" / "report.json");
  const nlohmann::json report = nlohmann::json::parse(report_in);
  EXPECT_EQ(report["frames"], 10);
  EXPECT_EQ(report["frame_indices"].size(), 10u);
  EXPECT_EQ(report["frame_indices"][9], 9);
  EXPECT_EQ(report["reinitializations"], 3.0);
  EXPECT_EQ(report["chunks"].size(), 3u);
  // A missing chunk file is named.
  fs::remove(fs::path(dirs[1]) / "motion.bvh");
  EXPECT_FALSE(MergeTrackChunks(dirs, chunks, (dir / "out2").string(), &error));
  EXPECT_NE(error.find("motion.bvh"), std::string::npos);
}

/// overlay/cam00.avi of a track chunk (FFV1, lossless): frame f is grey 10 * chunk + (f - first).
void WriteOverlay(const fs::path& dir, int chunk, int first, int end) {
  fs::create_directories(dir / "overlay");
  cv::VideoWriter w((dir / "overlay" / "cam00.avi").string(),
                    cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 25.0, cv::Size(16, 16), true);
  ASSERT_TRUE(w.isOpened());
  for (int f = first; f < end; ++f)
    w.write(cv::Mat(16, 16, CV_8UC3, cv::Scalar::all(10 * chunk + (f - first))));
}

TEST(MergeTrackChunks, JoinsOverlayVideosFrameByFrameFromTheOwningChunk) {
  const fs::path dir = TempDir("merge_overlay");
  const std::vector<ChunkRange> chunks = {{0, 6, 0, 4}, {4, 10, 4, 8}, {8, 10, 8, 10}};
  std::vector<std::string> dirs;
  for (int k = 0; k < 3; ++k) {
    dirs.push_back((dir / ("c" + std::to_string(k))).string());
    WriteTrackChunk(dirs.back(), chunks[k].first, chunks[k].end, 0.0);
    WriteOverlay(dirs.back(), k, chunks[k].first, chunks[k].end);
  }
  std::string error;
  ASSERT_TRUE(MergeTrackChunks(dirs, chunks, (dir / "out").string(), &error)) << error;
  cv::VideoCapture merged((dir / "out" / "overlay" / "cam00.avi").string());
  ASSERT_TRUE(merged.isOpened());
  // Overlaps 4-5 and 8-9 come from the later chunk, which owns them.
  const std::vector<int> expected = {0, 1, 2, 3, 10, 11, 12, 13, 20, 21};
  cv::Mat image;
  for (int f = 0; f < 10; ++f) {
    ASSERT_TRUE(merged.read(image)) << "frame " << f;
    EXPECT_EQ(image.at<cv::Vec3b>(8, 8)[0], expected[f]) << "frame " << f;
  }
  EXPECT_FALSE(merged.read(image)) << "10 frames, each once";
}

}  // namespace
}  // namespace mvcap
