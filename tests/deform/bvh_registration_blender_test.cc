// `mvcap animate` of a scan that was not made for the skeleton (MakeHuman's base mesh as
// shipped: decimetres, y up, A-pose, helper geometry) by CMU BVH motions whose rest pose is a
// T-pose (14_19 with its Daz-style skeleton), compared per frame with an independent skinning:
// Blender 3.4's automatic (bone heat) weights on MakeHuman's own joints, deformed by the same
// BVH (tests/deform/blender_skin_reference.py). Labelled slow; skipped without ../shared/data or
// Blender. MVCAP_ANIMATE_EXTRA (environment) adds options to `mvcap animate` for measurements
// (e.g. "--no-rereference --max-markers 200"); MVCAP_ANIMATE_SCAN replaces the scan animated.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "deform/laplacian.h"
#include "deform/mesh_io.h"
#include "deform/point_grid.h"
#include "deform/scan_import.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

std::string SharedData(const std::string& rel) {
  return std::string(MVCAP_SHARED_DATA_DIR) + "/" + rel;
}

int Shell(const std::string& cmd) { return std::system(cmd.c_str()); }

// The targets (printed per motion as frames meeting them): pose within 3% of the height of
// Blender's after a per-frame similarity alignment, volume within 8% (1% with
// --preserve-volume), no fold-over after the repair, no frame with edge distortion above 0.10
// that Blender's skinning lacks. They are not all met (see the printed counts); what is
// asserted is the registration: a misregistered scan (the PCA alignment before this, facing
// ambiguous) was 13.6% of the height from Blender's pose, a registered one measures 2.6-6%;
// and the volume: marker quaternion signs chosen by w >= 0 split the markers of a performer
// facing away from the reference pose (94_01) and lost 32-60% of the volume, the mean
// rotation's hemisphere measures -1.2% to -17.6% (Blender's skinning itself -9.6% to +7.6%).
// The defaults (rings at mid-bone, none off a hand's chain; hands turned onto the scan's; the
// middle of each marked bone turning rigidly with it; one local rigidity round) are also held to
// no fold-over after the repair and to a volume change within kDefaultVolumeChange in every
// frame: measured worst -7.1 / -7.6 / -9.1% (94_01 / 01_01 / 14_19; Blender's skinning -9.6% on
// that 14_19 frame), no flipped triangle. Before the rotation regions and the rigidity round
// these frames lost up to 9.9 / 10.8 / 11.0%; markers at the joints (--joint-markers) lose up
// to 17.4% and fold 4 triangles of 14_19. Not asserted when MVCAP_ANIMATE_EXTRA changes the
// options.
constexpr double kTargetMeanDistanceOverHeight = 0.03;
constexpr double kTargetVolumeChange = 0.08;
constexpr double kTargetVolumeChangePreserved = 0.01;
constexpr double kTargetEdgeDistortion = 0.10;
constexpr double kRegisteredMeanDistanceOverHeight = 0.07;
constexpr double kRegisteredVolumeChange = 0.20;
constexpr double kDefaultVolumeChange = 0.10;
// MakeHuman's arms: shoulder to wrist, below the horizontal (default.mhskel's joints).
constexpr double kShippedArmsBelowHorizontalDeg = 46.7;

// dst ~ s R src + t (Umeyama); returns src mapped.
Eigen::MatrixX3d AlignSimilarity(const Eigen::MatrixX3d& src, const Eigen::MatrixX3d& dst) {
  const Eigen::Matrix3Xd S = src.transpose(), D = dst.transpose();
  const Eigen::Matrix4d T = Eigen::umeyama(S, D, true);
  return ((T.topLeftCorner<3, 3>() * S).colwise() + T.topRightCorner<3, 1>()).transpose();
}

struct Motion {
  const char* file;
  int last_frame;
};

// Body parts for the per-part error breakdown: each body vertex belongs to the closest bone of
// MakeHuman's own skeleton (default.mhskel: a joint is the centroid of its vertex group in
// base.obj), the 21 bones tests/deform/blender_skin_reference.py gives Blender.
constexpr const char* kPartNames[] = {"torso",     "head+neck", "l collar",    "l upper arm",
                                      "l forearm", "l hand",    "l thigh",     "l shin",
                                      "l foot",    "r collar",  "r upper arm", "r forearm",
                                      "r hand",    "r thigh",   "r shin",      "r foot"};
constexpr int kNumParts = 16;

// Per body vertex (body's order) its part index into kPartNames.
std::vector<int> MakeHumanBodyParts(const TriMesh& body) {
  std::vector<Eigen::Vector3d> verts;
  {
    std::ifstream in(std::string(MVCAP_SHARED_DATA_DIR) + "/body/makehuman/base.obj");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("v ", 0) == 0) {
        std::istringstream ss(line.substr(2));
        Eigen::Vector3d v;
        ss >> v.x() >> v.y() >> v.z();
        verts.push_back(v);
      }
  }
  nlohmann::json skel;
  std::ifstream(std::string(MVCAP_SHARED_DATA_DIR) + "/body/makehuman/default.mhskel") >> skel;
  auto joint = [&](const std::string& bone, const std::string& end) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    const auto& ids = skel["joints"][skel["bones"][bone][end].get<std::string>()];
    for (int i : ids) c += verts[i];
    return Eigen::Vector3d(c / static_cast<double>(ids.size()));
  };
  struct Segment {
    Eigen::Vector3d a, b;
    int part;
  };
  std::vector<Segment> segments = {{joint("root", "head"), joint("spine04", "head"), 0},
                                   {joint("spine04", "head"), joint("spine02", "head"), 0},
                                   {joint("spine02", "head"), joint("neck01", "head"), 0},
                                   {joint("neck01", "head"), joint("head", "head"), 1},
                                   {joint("head", "head"), joint("head", "tail"), 1}};
  for (const char* s : {".L", ".R"}) {
    const std::string x(s);
    const int side = x == ".L" ? 0 : 7;
    segments.push_back({joint("clavicle" + x, "head"), joint("upperarm01" + x, "head"), 2 + side});
    segments.push_back(
        {joint("upperarm01" + x, "head"), joint("lowerarm01" + x, "head"), 3 + side});
    segments.push_back({joint("lowerarm01" + x, "head"), joint("wrist" + x, "head"), 4 + side});
    segments.push_back({joint("wrist" + x, "head"), joint("finger3-3" + x, "tail"), 5 + side});
    segments.push_back({joint("root", "head"), joint("upperleg01" + x, "head"), 0});
    segments.push_back(
        {joint("upperleg01" + x, "head"), joint("lowerleg01" + x, "head"), 6 + side});
    segments.push_back({joint("lowerleg01" + x, "head"), joint("foot" + x, "head"), 7 + side});
    segments.push_back({joint("foot" + x, "head"), joint("toe3-3" + x, "tail"), 8 + side});
  }
  std::vector<int> part(body.V.rows(), 0);
  for (Eigen::Index v = 0; v < body.V.rows(); ++v) {
    const Eigen::Vector3d p = body.V.row(v).transpose();
    double best = 1e300;
    for (const Segment& g : segments) {
      const Eigen::Vector3d ab = g.b - g.a;
      const double t = std::clamp((p - g.a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
      const double d = (g.a + t * ab - p).norm();
      if (d < best) {
        best = d;
        part[v] = g.part;
      }
    }
  }
  return part;
}

// Per part the volume of the cones from the part's vertex centroid to its faces (a face belongs
// to its first vertex's part): unchanged by a rigid motion of the part, changed by its shape.
std::vector<double> PartConeVolumes(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                    const std::vector<int>& part) {
  std::vector<Eigen::Vector3d> centre(kNumParts, Eigen::Vector3d::Zero());
  std::vector<int> count(kNumParts, 0);
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    centre[part[v]] += V.row(v).transpose(), ++count[part[v]];
  for (int p = 0; p < kNumParts; ++p) centre[p] /= std::max(1, count[p]);
  std::vector<double> out(kNumParts, 0.0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int p = part[F(f, 0)];
    const Eigen::Vector3d a = V.row(F(f, 0)).transpose() - centre[p],
                          b = V.row(F(f, 1)).transpose() - centre[p],
                          c = V.row(F(f, 2)).transpose() - centre[p];
    out[p] += a.dot(b.cross(c)) / 6.0;
  }
  return out;
}

struct FrameFigures {
  double mean_over_height, p95_over_height, volume_change, blender_volume_change, edge,
      blender_edge;
  int flipped;
};

class BvhRegistrationBlender : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(SharedData("body/makehuman/base.obj")) || !fs::exists(SharedData("mocap")))
      GTEST_SKIP() << "../shared/data (MakeHuman body, CMU mocap) absent";
    if (Shell("blender --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "blender not on the PATH";
    dir_ = fs::temp_directory_path() / ("mvcap_bvh_reg_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::string error, note;
    ASSERT_TRUE(ReadScanBody(SharedData("body/makehuman/base.obj"), &body_, &note, &error))
        << error;
    ASSERT_TRUE(WriteMesh((dir_ / "body.ply").string(), body_, &error)) << error;
  }
  void TearDown() override {
    if (!dir_.empty() && !::testing::Test::HasFailure()) fs::remove_all(dir_);
  }

  // Runs tests/deform/<script> (a Blender script on the MakeHuman body: BODY_PLY BASE_OBJ
  // MHSKEL, then `args`, then OUT_PREFIX) with `prefix` as OUT_PREFIX, its log beside it.
  void RunMakeHumanScript(const std::string& script, const std::string& args,
                          const fs::path& prefix) {
    const std::string cmd = "blender -b --factory-startup --python-exit-code 1 --python " +
                            std::string(MVCAP_SOURCE_DIR) + "/tests/deform/" + script + " -- " +
                            (dir_ / "body.ply").string() + " " +
                            SharedData("body/makehuman/base.obj") + " " +
                            SharedData("body/makehuman/default.mhskel") + " " + args + " " +
                            prefix.string() + " > " + prefix.string() + ".log 2>&1";
    EXPECT_EQ(Shell(cmd), 0) << "blender failed, see " << prefix << ".log";
  }

  // Blender's frames mapped to the body's vertex order, MakeHuman coordinates.
  std::vector<Eigen::MatrixX3d> BlenderFrames(const std::string& bvh, const std::string& frames,
                                              const std::string& tag) {
    // MVCAP_BLENDER_CACHE (environment): a folder keeping Blender's frames across runs (for
    // measurements; the frames depend only on the body, the motion and the frame list).
    const char* cache = std::getenv("MVCAP_BLENDER_CACHE");
    const fs::path prefix = (cache ? fs::path(cache) : dir_) / ("blender_" + tag + "_" + frames);
    const bool cached = cache && fs::exists(prefix.string() + ".bin");
    if (!cached) RunMakeHumanScript("blender_skin_reference.py", bvh + " " + frames, prefix);
    return ReadBlenderFrames(prefix);
  }

  // The frames of a Blender script's OUT_PREFIX.bin/.txt (the rest mesh first, then each
  // frame, Blender's vertex order), mapped to the body's vertex order by rest position.
  std::vector<Eigen::MatrixX3d> ReadBlenderFrames(const fs::path& prefix) {
    std::ifstream head(prefix.string() + ".txt");
    int V = 0, count = 0;
    head >> V >> count;
    std::vector<double> raw(static_cast<size_t>(V) * 3 * (count + 1));
    std::ifstream bin(prefix.string() + ".bin", std::ios::binary);
    bin.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 8));
    EXPECT_TRUE(bin) << prefix << ".bin";
    std::vector<Eigen::MatrixX3d> all;
    for (int f = 0; f <= count; ++f)
      all.push_back(Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
          raw.data() + static_cast<size_t>(f) * V * 3, V, 3));
    // Blender's importer may reorder vertices: map by rest position.
    const PointGrid grid(all[0], 0.05);
    std::vector<int> map(body_.V.rows());
    for (Eigen::Index v = 0; v < body_.V.rows(); ++v)
      grid.Nearest(body_.V.row(v).transpose(), &map[v]);
    std::vector<Eigen::MatrixX3d> out;
    for (int f = 1; f <= count; ++f) {
      Eigen::MatrixX3d M(body_.V.rows(), 3);
      for (Eigen::Index v = 0; v < body_.V.rows(); ++v) M.row(v) = all[f].row(map[v]);
      out.push_back(M);
    }
    return out;
  }

  // The body with its arms raised by `degrees` (blender_raise_arms.py), written as a PLY in the
  // body's vertex order; returns its path.
  fs::path RaisedArmsBody(double degrees) {
    const fs::path prefix = dir_ / "raised_arms";
    RunMakeHumanScript("blender_raise_arms.py", std::to_string(degrees), prefix);
    const std::vector<Eigen::MatrixX3d> raised = ReadBlenderFrames(prefix);
    EXPECT_EQ(raised.size(), 1u);
    TriMesh mesh = body_;
    if (!raised.empty()) mesh.V = raised[0];
    std::string error;
    const fs::path path = dir_ / "raised_arms.ply";
    EXPECT_TRUE(WriteMesh(path.string(), mesh, &error)) << error;
    return path;
  }

  // Runs mvcap animate; returns its frames and fills the report.
  std::vector<Eigen::MatrixX3d> MvcapFrames(const std::string& bvh, const std::string& frames,
                                            const std::string& tag, const std::string& extra,
                                            nlohmann::json* report) {
    const fs::path out = dir_ / ("mvcap_" + tag);
    // MVCAP_ANIMATE_SCAN (environment): another copy of base.obj (same vertices and groups in
    // the same order, e.g. turned and scaled) to animate instead, for measurements.
    const char* env_scan = std::getenv("MVCAP_ANIMATE_SCAN");
    const std::string scan = !scan_.empty() ? scan_.string()
                             : env_scan     ? std::string(env_scan)
                                            : SharedData("body/makehuman/base.obj");
    const std::string cmd = std::string("'") + MVCAP_BINARY + "' animate --scan " + scan +
                            " --bvh " + bvh + " --frames " + frames + " --format ply " + extra +
                            " --out " + out.string() + " > " + out.string() + ".log 2>&1";
    EXPECT_EQ(Shell(cmd), 0) << "mvcap animate failed, see " << out << ".log";
    std::ifstream in(out / "report.json");
    in >> *report;
    std::vector<Eigen::MatrixX3d> result;
    for (int f : (*report)["per_frame"]["source_frame"].get<std::vector<int>>()) {
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.ply", f);
      TriMesh m;
      std::string error;
      EXPECT_TRUE(ReadMesh((out / name).string(), &m, &error)) << error;
      result.push_back(m.V);
    }
    return result;
  }

  void CheckMotion(const Motion& motion, bool preserve_volume) {
    const std::string bvh = SharedData(std::string("mocap/") + motion.file);
    // The reference (T-pose) frame 0 and 9 frames spread over the take.
    std::string frames = "0";
    for (int k = 1; k <= 9; ++k) frames += "," + std::to_string(k * (motion.last_frame - 1) / 9);
    const std::string tag = std::string(motion.file) + (preserve_volume ? "_pv" : "") +
                            (scan_.empty() ? "" : "_raised_arms");
    nlohmann::json report;
    const std::string extra =
        std::string(preserve_volume ? "--preserve-volume " : "") +
        (std::getenv("MVCAP_ANIMATE_EXTRA") ? std::getenv("MVCAP_ANIMATE_EXTRA") : "");
    const auto ours = MvcapFrames(bvh, frames, tag, extra, &report);
    const auto theirs = BlenderFrames(bvh, frames, motion.file);
    ASSERT_EQ(ours.size(), theirs.size());
    ASSERT_FALSE(ours.empty());
    const Eigen::VectorXd h = body_.V.col(1);
    const double height = h.maxCoeff() - h.minCoeff();  // MakeHuman: y up
    const double rest_volume =
        EnclosedVolume(body_.V.rowwise() - body_.V.colwise().mean(), body_.F);
    const auto vol = report["per_frame"]["volume_change"].get<std::vector<double>>();
    const auto edge = report["per_frame"]["edge_distortion"].get<std::vector<double>>();
    const auto flips = report["per_frame"]["flipped_triangles"].get<std::vector<int>>();
    const std::vector<int> part = MakeHumanBodyParts(body_);
    std::vector<double> part_distance(kNumParts, 0.0), part_edge(kNumParts, 0.0),
        part_blender_edge(kNumParts, 0.0), part_shape_distance(kNumParts, 0.0),
        part_turn_deg(kNumParts, 0.0), part_axis_deg(kNumParts, 0.0);
    std::vector<int> part_vertices(kNumParts, 0), part_edges(kNumParts, 0);
    // Per part its cone volume's change (deform/ours and Blender's), summed over frames; ours
    // relative to the rest body in the output's units (its frame 0 volume over 1 + its change).
    const std::vector<double> rest_part = PartConeVolumes(body_.V, body_.F, part);
    const double ours_scale3 =
        EnclosedVolume(ours[0].rowwise() - ours[0].colwise().mean(), body_.F) / (1.0 + vol[0]) /
        rest_volume;
    std::vector<double> part_volume(kNumParts, 0.0), part_blender_volume(kNumParts, 0.0);
    for (int p : part) ++part_vertices[p];
    double worst_mean = 0.0;
    int met_distance = 0, met_volume = 0, met_flips = 0, met_edge = 0;
    for (size_t i = 0; i < ours.size(); ++i) {
      const Eigen::MatrixX3d aligned = AlignSimilarity(ours[i], theirs[i]);
      Eigen::VectorXd d = (aligned - theirs[i]).rowwise().norm();
      for (Eigen::Index v = 0; v < d.size(); ++v) part_distance[part[v]] += d[v];
      for (int p = 0; p < kNumParts; ++p) {
        // What is left after a rigid alignment of the part alone: its shape error (the rest
        // of part_distance is the part's pose: placement and turn).
        Eigen::MatrixX3d a(part_vertices[p], 3), b(part_vertices[p], 3);
        for (Eigen::Index v = 0, r = 0; v < d.size(); ++v)
          if (part[v] == p) {
            a.row(r) = aligned.row(v);
            b.row(r++) = theirs[i].row(v);
          }
        const Eigen::Matrix4d T = Eigen::umeyama(a.transpose(), b.transpose(), false);
        const Eigen::MatrixX3d moved =
            ((T.topLeftCorner<3, 3>() * a.transpose()).colwise() + T.topRightCorner<3, 1>())
                .transpose();
        part_shape_distance[p] += (moved - b).rowwise().norm().sum();
        part_turn_deg[p] +=
            Eigen::AngleAxisd(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).angle() * 180.0 / M_PI;
        // The turn of the part's long axis alone (its principal direction): the rest of the
        // turn is a twist about that axis.
        auto axis = [](const Eigen::MatrixX3d& P) {
          const Eigen::MatrixX3d c = P.rowwise() - P.colwise().mean();
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c.transpose() * c);
          return Eigen::Vector3d(es.eigenvectors().col(2));
        };
        part_axis_deg[p] += std::acos(std::min(1.0, std::abs(axis(a).dot(axis(b))))) * 180.0 / M_PI;
      }
      for (Eigen::Index f = 0; f < body_.F.rows(); ++f)
        for (int c = 0; c < 3; ++c) {
          const int a = body_.F(f, c), b = body_.F(f, (c + 1) % 3);
          const double rest = (body_.V.row(a) - body_.V.row(b)).norm();
          if (!(rest > 0)) continue;
          part_edge[part[a]] += std::abs((aligned.row(a) - aligned.row(b)).norm() / rest - 1.0);
          part_blender_edge[part[a]] +=
              std::abs((theirs[i].row(a) - theirs[i].row(b)).norm() / rest - 1.0);
          ++part_edges[part[a]];
        }
      {
        const std::vector<double> o = PartConeVolumes(ours[i], body_.F, part),
                                  t = PartConeVolumes(theirs[i], body_.F, part);
        for (int p = 0; p < kNumParts; ++p) {
          part_volume[p] += o[p] / (ours_scale3 * rest_part[p]) - 1.0;
          part_blender_volume[p] += t[p] / rest_part[p] - 1.0;
        }
      }
      FrameFigures ff;
      ff.mean_over_height = d.mean() / height;
      std::sort(d.data(), d.data() + d.size());
      ff.p95_over_height = d[static_cast<Eigen::Index>(0.95 * (d.size() - 1))] / height;
      ff.volume_change = vol[i];
      ff.blender_volume_change =
          EnclosedVolume(theirs[i].rowwise() - theirs[i].colwise().mean(), body_.F) / rest_volume -
          1.0;
      ff.edge = edge[i];
      ff.blender_edge = MeanEdgeLengthDistortion(body_.V, theirs[i], body_.F);
      ff.flipped = flips[i];
      std::printf(
          "[ info ] %s frame %s: mean %.2f%% p95 %.2f%% of height; volume %+.2f%% "
          "(blender %+.2f%%); edge %.3f (blender %.3f); flipped %d\n",
          tag.c_str(), std::to_string(report["per_frame"]["source_frame"][i].get<int>()).c_str(),
          100 * ff.mean_over_height, 100 * ff.p95_over_height, 100 * ff.volume_change,
          100 * ff.blender_volume_change, ff.edge, ff.blender_edge, ff.flipped);
      worst_mean = std::max(worst_mean, ff.mean_over_height);
      EXPECT_LT(ff.mean_over_height, kRegisteredMeanDistanceOverHeight) << tag << " frame " << i;
      EXPECT_LT(std::abs(ff.volume_change), kRegisteredVolumeChange) << tag << " frame " << i;
      if (!std::getenv("MVCAP_ANIMATE_EXTRA") && scan_.empty()) {
        EXPECT_LT(std::abs(ff.volume_change), kDefaultVolumeChange) << tag << " frame " << i;
        EXPECT_EQ(ff.flipped, 0) << tag << " frame " << i;
      }
      met_distance += ff.mean_over_height < kTargetMeanDistanceOverHeight;
      met_volume += std::abs(ff.volume_change) <
                    (preserve_volume ? kTargetVolumeChangePreserved : kTargetVolumeChange);
      met_flips += ff.flipped == 0;
      met_edge += ff.edge <= kTargetEdgeDistortion || ff.blender_edge > kTargetEdgeDistortion;
    }
    std::printf(
        "[ info ] %s: of %zu frames, %d within 3%% of the height, %d with volume within "
        "%s, %d without fold-overs, %d without an edge distortion above 0.10 that "
        "Blender lacks\n",
        tag.c_str(), ours.size(), met_distance, met_volume, preserve_volume ? "1%" : "8%",
        met_flips, met_edge);
    const double total_distance = std::accumulate(part_distance.begin(), part_distance.end(), 0.0);
    for (int p = 0; p < kNumParts; ++p)
      std::printf(
          "[ info ] %s part %-11s: %5d vertices, %4.1f%% of the distance error, mean "
          "%.2f%% of height (%.2f%% after a rigid fit of the part alone, which turns it %.1f deg, "
          "its long axis %.1f deg); edge "
          "distortion %.3f (blender %.3f)\n",
          tag.c_str(), kPartNames[p], part_vertices[p], 100 * part_distance[p] / total_distance,
          100 * part_distance[p] / std::max(1, part_vertices[p]) / ours.size() / height,
          100 * part_shape_distance[p] / std::max(1, part_vertices[p]) / ours.size() / height,
          part_turn_deg[p] / ours.size(), part_axis_deg[p] / ours.size(),
          part_edge[p] / std::max(1, part_edges[p]),
          part_blender_edge[p] / std::max(1, part_edges[p]));
    for (int p = 0; p < kNumParts; ++p)
      std::printf(
          "[ info ] %s part %-11s: cone volume change (mean over frames) %+.1f%% (blender "
          "%+.1f%%)\n",
          tag.c_str(), kPartNames[p], 100 * part_volume[p] / ours.size(),
          100 * part_blender_volume[p] / ours.size());
    std::printf("[ info ] %s: worst per-frame mean distance %.2f%% of height\n", tag.c_str(),
                100 * worst_mean);
  }

  fs::path dir_;
  TriMesh body_;
  fs::path scan_;  // the scan animated instead of the shipped body (RaisedArmsBody)
};

TEST_F(BvhRegistrationBlender, Cmu94_01IndianDance) {
  CheckMotion({"cmu_94_01_indian_dance.bvh", 3602}, false);
}
TEST_F(BvhRegistrationBlender, Cmu94_01IndianDancePreservedVolume) {
  CheckMotion({"cmu_94_01_indian_dance.bvh", 3602}, true);
}
TEST_F(BvhRegistrationBlender, Cmu01_01Hops) {
  CheckMotion({"cmu_01_01_hop_fairmotion.bvh", 2752}, false);
}
TEST_F(BvhRegistrationBlender, Cmu14_19DazSkeleton) { CheckMotion({"cmu_14_19.bvh", 2727}, false); }

// The shipped body hangs its arms 46.7 degrees below the horizontal (an A-pose). The same body
// with its arms raised to 4 degrees below the horizontal (a T-pose scan, its shoulders posed by
// Blender's skinning) is registered, driven by the same motions and compared with Blender's
// skinning of the shipped body: the pose must hold (kRegisteredMeanDistanceOverHeight,
// kRegisteredVolumeChange); the default figures are held for the shipped body only. FairMotion's
// 01_01 and Daz's 14_19 rest in a T-pose: measured worst frame 3.00 / 4.24% of the height, volume
// -8.3 / -7.0%, 0 / 19 flipped triangles (14_19's in 4 frames with an edge distortion above
// 0.10; the raised shoulders are Blender's crease). Before the shoulders of raised arms were kept
// off the armpits (deform/bvh_registration.cc, LimbRoot), their upper arms came out 0.10 m long.
TEST_F(BvhRegistrationBlender, ArmsRaisedToTheHorizontal) {
  scan_ = RaisedArmsBody(kShippedArmsBelowHorizontalDeg - 4.0);
  CheckMotion({"cmu_01_01_hop_fairmotion.bvh", 2752}, false);
  CheckMotion({"cmu_14_19.bvh", 2727}, false);
}
// Not met (disabled until it is): CMU 94_01's skeleton rests with its arms hanging straight
// down, so the raised scan needs its arms swung about 86 degrees, and the rest-pose fit settles
// with the arms turned the wrong way (LeftShoulder -64/-105 degrees): 26% of the height from
// Blender's pose, 618 flipped triangles.
TEST_F(BvhRegistrationBlender, DISABLED_ArmsRaisedToTheHorizontalCmu94_01) {
  scan_ = RaisedArmsBody(kShippedArmsBelowHorizontalDeg - 4.0);
  CheckMotion({"cmu_94_01_indian_dance.bvh", 3602}, false);
}

}  // namespace
}  // namespace mvcap
