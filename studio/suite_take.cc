#include "studio/suite_take.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "calibration/rig.h"
#include "core/parallel_for.h"
#include "deform/skinned_mesh.h"
#include "studio/internal/mix_seed.h"
#include "studio/take_writer.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

std::string Frame6(int frame) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%06d", frame);
  return buf;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

/// The retargeted poses, lifted or lowered so the body's lowest point over the take is on the
/// floor; `lowest` gets each frame's lowest point after the shift.
std::vector<Pose> PlaceOnFloor(const SkinnedMesh& body, std::vector<Pose> poses,
                               std::vector<double>* lowest) {
  lowest->clear();
  for (const Pose& p : poses) lowest->push_back(SkinVertices(body, p).col(2).minCoeff());
  const double floor_gap = *std::min_element(lowest->begin(), lowest->end());
  for (Pose& p : poses) p.root_translation.z() -= floor_gap;
  for (double& z : *lowest) z -= floor_gap;
  return poses;
}

/// Every camera's frame at half size with the mask outline in green, 4 per row.
cv::Mat ContactSheet(const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks) {
  std::vector<cv::Mat> tiles;
  for (size_t c = 0; c < images.size(); ++c) {
    cv::Mat tile = images[c].clone();
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(masks[c].clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(tile, contours, -1, cv::Scalar(0, 255, 0), 1);
    cv::resize(tile, tile, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    tiles.push_back(tile);
  }
  const int per_row = 4;
  while (tiles.size() % per_row) tiles.push_back(cv::Mat::zeros(tiles[0].size(), tiles[0].type()));
  std::vector<cv::Mat> rows;
  for (size_t r = 0; r < tiles.size(); r += per_row) {
    cv::Mat row;
    cv::hconcat(std::vector<cv::Mat>(tiles.begin() + r, tiles.begin() + r + per_row), row);
    rows.push_back(row);
  }
  cv::Mat sheet;
  cv::vconcat(rows, sheet);
  return sheet;
}

nlohmann::json SetupJson(const SuiteTakeSpec& spec, const SuiteTakeReport& r) {
  const BodyParams& b = spec.body;
  const Lighting& l = spec.scene.lighting;
  return {{"bvh", fs::path(spec.bvh_path).filename().string()},
          {"first_bvh_frame", r.first_bvh_frame},
          {"bvh_step", spec.bvh_step},
          {"frames", r.frames},
          {"fps", r.fps},
          {"body",
           {{"makehuman", !spec.makehuman_dir.empty()},
            {"height_m", b.height_m},
            {"girth_scale", b.girth_scale},
            {"shoulder_width_scale", b.shoulder_width_scale},
            {"leg_length_scale", b.leg_length_scale},
            {"target_triangles", b.target_triangles}}},
          {"shadow_lamp_in_world",
           {l.shadow_lamp_in_world.x(), l.shadow_lamp_in_world.y(), l.shadow_lamp_in_world.z()}},
          {"shadow_strength", l.shadow_strength},
          {"shadow_blur_m", l.shadow_blur_m},
          {"floor_seed", spec.scene.room.texture_seed},
          {"noise_sigma", spec.scene.noise_sigma},
          {"leg_scale", r.retarget.leg_scale},
          {"root_path_extent_m", r.retarget.root_path_extent_m},
          {"max_limb_direction_error_deg", r.retarget.max_direction_error_deg},
          {"median_lowest_vertex_m", r.median_lowest_vertex_m}};
}

/// Ground truth: joints (standard names), the identity joint map, frame times.
void WriteGroundTruth(const fs::path& gt, const SkinnedMesh& body, const std::vector<Pose>& poses,
                      const SuiteTakeSpec& spec, const SuiteTakeReport& r) {
  fs::create_directories(gt);
  std::ostringstream joints, map, frames;
  joints << std::setprecision(9) << "frame,joint,x,y,z\n";
  for (size_t f = 0; f < poses.size(); ++f) {
    const Eigen::MatrixX3d P = JointPositions(body.skeleton, poses[f]);
    for (int j = 0; j < P.rows(); ++j)
      joints << f << "," << body.skeleton.names[j] << "," << P(j, 0) << "," << P(j, 1) << ","
             << P(j, 2) << "\n";
  }
  map << "bvh_name,standard_name,file\n";
  for (const std::string& name : body.skeleton.names) map << name << "," << name << ",joints.csv\n";
  frames << std::setprecision(9) << "frame,time_s,bvh_frame\n";
  for (int f = 0; f < r.frames; ++f)
    frames << f << "," << f / r.fps << "," << r.first_bvh_frame + f * spec.bvh_step << "\n";
  WriteText(gt / "joints.csv", joints.str());
  WriteText(gt / "joint_map.csv", map.str());
  WriteText(gt / "frames.csv", frames.str());
  WriteText(gt / "setup.json", SetupJson(spec, r).dump(1) + "\n");
}

/// Renders every frame and camera: videos, clean plates, masks, and the contact sheet.
void RenderTake(const fs::path& dir, const Rig& rig, const SkinnedMesh& body,
                const std::vector<Pose>& poses, const SuiteTakeSpec& spec, double fps) {
  std::string error;
  SyntheticTakeOptions take_options;
  take_options.fps = fps;
  auto writer = SyntheticTakeWriter::Open(dir.string(), rig, take_options, &error);
  if (!writer) throw std::runtime_error(error);
  const int n = static_cast<int>(rig.cameras.size());
  std::vector<std::unique_ptr<SceneRenderer>> scenes(n);
  ParallelForStrided(n, spec.threads, [&](int c) {
    scenes[c] = std::make_unique<SceneRenderer>(rig.cameras[c], spec.scene);
    fs::create_directories(dir / "masks" / rig.cameras[c].name);
  });
  Eigen::VectorXi face_labels(body.mesh.F.rows());
  for (Eigen::Index f = 0; f < body.mesh.F.rows(); ++f)
    face_labels[f] = body.labels[body.mesh.F(f, 0)];
  std::vector<cv::Mat> images(n), masks(n);
  std::vector<std::string> failures(n);
  const int middle = static_cast<int>(poses.size()) / 2;
  for (int f = 0; f < static_cast<int>(poses.size()); ++f) {
    const Eigen::MatrixX3d V = SkinVertices(body, poses[f]);
    ParallelForStrided(n, spec.threads, [&](int c) {
      scenes[c]->RenderFrame(V, body.mesh.F, face_labels, body.mesh.V, MixSeed(spec.seed, 3, c, f),
                             &images[c], &masks[c]);
      const fs::path mask = dir / "masks" / rig.cameras[c].name / (Frame6(f) + ".png");
      if (!cv::imwrite(mask.string(), masks[c])) failures[c] = mask.string() + ": cannot write";
    });
    for (const std::string& e : failures)
      if (!e.empty()) throw std::runtime_error(e);
    writer->Add(images);
    if (f == middle &&
        !cv::imwrite((dir / "contact_sheet.png").string(), ContactSheet(images, masks)))
      throw std::runtime_error((dir / "contact_sheet.png").string() + ": cannot write");
  }
  for (int c = 0; c < n; ++c)
    if (!writer->SetBackground(c, scenes[c]->RenderCleanPlate(MixSeed(spec.seed, 4, c, 0)), &error))
      throw std::runtime_error(error);
  if (!writer->Finish(&error)) throw std::runtime_error(error);
}

}  // namespace

void SuiteTakeSpec::Check() const {
  if (bvh_path.empty()) throw std::invalid_argument("SuiteTakeSpec: bvh_path is empty");
  if (frames < 2 || frames > 10000)
    throw std::invalid_argument("SuiteTakeSpec: frames must be in [2, 10000]");
  if (bvh_step < 1) throw std::invalid_argument("SuiteTakeSpec: bvh_step must be >= 1");
  if (first_bvh_frame < -1)
    throw std::invalid_argument("SuiteTakeSpec: first_bvh_frame must be >= -1");
  if (threads < 1) throw std::invalid_argument("SuiteTakeSpec: threads must be >= 1");
  if (makehuman_dir.empty()) body.Check();
  rig.Check();
  scene.Check();
  retarget.Check();
}

SceneRenderer::Options SuiteTakeSpec::ShadowedScene(uint64_t floor_seed) {
  SceneRenderer::Options s;
  s.room.texture_seed = floor_seed;
  s.lighting.shadow_lamp_in_world = Eigen::Vector3d(2.2, -1.4, 3.9);
  s.lighting.shadow_strength = 0.72;
  s.lighting.shadow_blur_m = 0.02;
  s.lighting.lights[0].direction_to_light_in_world = s.lighting.shadow_lamp_in_world;
  return s;
}

std::string SuiteTakeReport::BriefReport() const {
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << frames << " frames at " << fps
    << " fps from BVH frame " << first_bvh_frame << "; " << retarget.BriefReport()
    << "; median lowest point " << median_lowest_vertex_m << " m; " << std::setprecision(1)
    << seconds << " s";
  return s.str();
}

bool WriteSuiteTake(const SuiteTakeSpec& spec, const std::string& out_dir, SuiteTakeReport* report,
                    std::string* error) {
  spec.Check();
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path out = fs::absolute(out_dir).lexically_normal();
  if (fs::exists(out)) {
    *error = out.string() + ": exists already";
    return false;
  }
  const fs::path tmp =
      out.parent_path() / ("." + out.filename().string() + ".tmp-" + std::to_string(::getpid()));
  SuiteTakeReport local;
  SuiteTakeReport& r = report ? *report : local;
  try {
    BvhMotion motion;
    if (!ReadBvh(spec.bvh_path, &motion, error)) return false;
    std::vector<int> match;
    if (!MatchBvhStandardJoints(motion, &match, error)) {
      *error = spec.bvh_path + ": " + *error;
      return false;
    }
    r.frames = spec.frames;
    r.fps = 1.0 / (motion.frame_time_s * spec.bvh_step);
    r.first_bvh_frame =
        spec.first_bvh_frame >= 0
            ? spec.first_bvh_frame
            : FastestBvhWindow(motion, match, spec.frames, spec.bvh_step, spec.retarget.axes);
    if (r.first_bvh_frame + (spec.frames - 1) * spec.bvh_step >= motion.num_frames()) {
      *error = spec.bvh_path + ": the take runs past the motion's last frame";
      return false;
    }
    std::vector<int> bvh_frames;
    for (int f = 0; f < spec.frames; ++f)
      bvh_frames.push_back(r.first_bvh_frame + f * spec.bvh_step);
    SkinnedMesh body;
    if (spec.makehuman_dir.empty())
      body = GenerateBody(spec.body);
    else if (!ReadMakeHumanBody(spec.makehuman_dir, &body, error))
      return false;
    std::vector<Pose> poses;
    if (!RetargetBvh(motion, body.skeleton, bvh_frames, spec.retarget, &poses, &r.retarget,
                     error)) {
      *error = spec.bvh_path + ": " + *error;
      return false;
    }
    std::vector<double> lowest;
    poses = PlaceOnFloor(body, poses, &lowest);
    std::nth_element(lowest.begin(), lowest.begin() + lowest.size() / 2, lowest.end());
    r.median_lowest_vertex_m = lowest[lowest.size() / 2];

    fs::remove_all(tmp);
    fs::create_directories(tmp);
    const Rig rig = MakeRingRig(spec.rig);
    if (!WriteRig((tmp / "rig.yaml").string(), rig, error)) throw std::runtime_error(*error);
    RenderTake(tmp, rig, body, poses, spec, r.fps);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    WriteGroundTruth(tmp / "gt", body, poses, spec, r);
    fs::rename(tmp, out);
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    *error = e.what();
    return false;
  }
  return true;
}

}  // namespace mvcap
