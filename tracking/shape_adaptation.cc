#include "tracking/shape_adaptation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "core/parallel_for.h"
#include "render/rasterizer.h"
#include "tracking/pose_space.h"
#include "tracking/silhouette.h"

namespace mvcap {
namespace {

using J = StandardJoint;
constexpr int I(J j) { return static_cast<int>(j); }

struct GroupDef {
  const char* name;
  bool girth;  // false: length scale
  std::vector<int> joints;
};

const std::vector<GroupDef>& Groups() {
  static const std::vector<GroupDef> groups = {
      {"torso_length", false, {I(J::kPelvis), I(J::kSpine), I(J::kChest)}},
      {"torso_girth", true, {I(J::kPelvis), I(J::kSpine), I(J::kChest)}},
      {"thigh_length", false, {I(J::kLeftHip), I(J::kRightHip)}},
      {"shin_length", false, {I(J::kLeftKnee), I(J::kRightKnee)}},
      {"leg_girth", true, {I(J::kLeftHip), I(J::kRightHip), I(J::kLeftKnee), I(J::kRightKnee)}},
      {"upper_arm_length", false, {I(J::kLeftShoulder), I(J::kRightShoulder)}},
      {"forearm_length", false, {I(J::kLeftElbow), I(J::kRightElbow)}},
      {"arm_girth",
       true,
       {I(J::kLeftShoulder), I(J::kRightShoulder), I(J::kLeftElbow), I(J::kRightElbow)}},
  };
  return groups;
}

void CheckGroup(int group) {
  if (group < 0 || group >= kNumShapeGroups)
    throw std::invalid_argument("shape group " + std::to_string(group) + " out of range");
}

// A camera seeing the same scene at 1/n resolution (pixel-centre convention: c' = (c+0.5)/n-0.5).
Camera Downsampled(const Camera& c, int n) {
  if (n == 1) return c;
  Camera d = c;
  d.image_width = c.image_width / n;
  d.image_height = c.image_height / n;
  d.K(0, 0) /= n;
  d.K(1, 1) /= n;
  d.K(0, 2) = (c.K(0, 2) + 0.5) / n - 0.5;
  d.K(1, 2) = (c.K(1, 2) + 0.5) / n - 0.5;
  return d;
}

cv::Mat DownsampledMask(const cv::Mat& mask, int n, int width, int height) {
  cv::Mat binary = mask > 0;
  if (n == 1) return binary;
  cv::Mat small;
  cv::resize(binary, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return small >= 128;
}

}  // namespace

void ShapeParams::Check() const {
  for (int j = 0; j < kNumStandardJoints; ++j)
    for (double s : {length_scale[j], girth_scale[j]})
      if (!std::isfinite(s) || s < 0.5 || s > 2.0)
        throw std::invalid_argument("ShapeParams: scale of segment " + StandardJointName(j) +
                                    " is " + std::to_string(s) + ", outside [0.5, 2]");
}

std::string ShapeParams::BriefReport() const {
  std::ostringstream s;
  s.precision(4);
  for (int g = 0; g < kNumShapeGroups; ++g) {
    const double v = GetShapeGroup(g, *this);
    if (v != 1.0) s << (s.tellp() > 0 ? " " : "") << ShapeGroupName(g) << "=" << v;
  }
  return s.tellp() > 0 ? s.str() : "identity";
}

const std::string& ShapeGroupName(int group) {
  CheckGroup(group);
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const GroupDef& g : Groups()) n.push_back(g.name);
    return n;
  }();
  return names[group];
}

void SetShapeGroup(int group, double value, ShapeParams* shape) {
  CheckGroup(group);
  const GroupDef& g = Groups()[group];
  for (int j : g.joints) (g.girth ? shape->girth_scale : shape->length_scale)[j] = value;
}

double GetShapeGroup(int group, const ShapeParams& shape) {
  CheckGroup(group);
  const GroupDef& g = Groups()[group];
  return (g.girth ? shape.girth_scale : shape.length_scale)[g.joints.front()];
}

SkinnedMesh ApplyShape(const SkinnedMesh& body, const ShapeParams& shape) {
  shape.Check();
  const Skeleton& sk = body.skeleton;
  if (sk.num_joints() != kNumStandardJoints)
    throw std::invalid_argument("ApplyShape: the template has " + std::to_string(sk.num_joints()) +
                                " joints, not the 19 standard");
  for (int j = 0; j < kNumStandardJoints; ++j)
    if (sk.names[j] != StandardJointName(j))
      throw std::invalid_argument("ApplyShape: joint " + std::to_string(j) + " is \"" +
                                  sk.names[j] + "\", not \"" + StandardJointName(j) + "\"");
  const int nj = kNumStandardJoints;
  // Bone axis per segment: its first child's offset, or (leaf) its own offset.
  std::vector<Eigen::Vector3d> axis(nj, Eigen::Vector3d::Zero());
  std::vector<bool> has_child(nj, false);
  for (int c = 1; c < nj; ++c) {
    const int p = sk.parents[c];
    if (!has_child[p] && sk.rest_offsets[c].norm() > 1e-9) {
      axis[p] = sk.rest_offsets[c].normalized();
      has_child[p] = true;
    }
  }
  for (int j = 0; j < nj; ++j)
    if (!has_child[j])
      axis[j] = sk.rest_offsets[j].norm() > 1e-9 ? sk.rest_offsets[j].normalized()
                                                 : Eigen::Vector3d::UnitZ().eval();
  auto scaled = [&](int j, const Eigen::Vector3d& d) -> Eigen::Vector3d {
    const Eigen::Vector3d along = d.dot(axis[j]) * axis[j];
    return shape.length_scale[j] * along + shape.girth_scale[j] * (d - along);
  };
  SkinnedMesh out = body;
  for (int c = 1; c < nj; ++c)
    out.skeleton.rest_offsets[c] = scaled(sk.parents[c], sk.rest_offsets[c]);
  const Eigen::MatrixX3d p = sk.RestPositions();
  const Eigen::MatrixX3d q = out.skeleton.RestPositions();
  for (int i = 0; i < body.num_vertices(); ++i) {
    const Eigen::Vector3d x = body.mesh.V.row(i).transpose();
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    for (int k = 0; k < kMaxSkinInfluences; ++k) {
      const int j = body.weight_joints(i, k);
      if (j < 0) continue;
      y += body.weights(i, k) * (q.row(j).transpose() + scaled(j, x - p.row(j).transpose()));
    }
    out.mesh.V.row(i) = y.transpose();
  }
  return out;
}

void ShapeAdaptOptions::Check() const {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("ShapeAdaptOptions: " + what);
  };
  if (!(min_scale >= 0.5 && min_scale < 1.0)) bad("min_scale must be in [0.5, 1)");
  if (!(max_scale > 1.0 && max_scale <= 2.0)) bad("max_scale must be in (1, 2]");
  if (downsample < 1 || downsample > 8) bad("downsample must be in 1..8");
  if (!(initial_step > 0 && min_step > 0 && min_step <= initial_step))
    bad("need 0 < min_step <= initial_step");
  if (max_evaluations < 1) bad("max_evaluations must be >= 1");
  if (refit_rounds < 0) bad("refit_rounds must be >= 0");
  if (!(refit_overshoot >= 0.0 && refit_overshoot <= 2.0)) bad("refit_overshoot must be in [0, 2]");
  if (threads < 1) bad("threads must be >= 1");
  tracker.Check();
}

const char* TerminationName(ShapeAdaptTermination t) {
  switch (t) {
    case ShapeAdaptTermination::kNotRun:
      return "not run";
    case ShapeAdaptTermination::kConverged:
      return "converged";
    case ShapeAdaptTermination::kEvaluationLimit:
      return "evaluation limit";
  }
  return "?";
}

std::string ShapeAdaptSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "shape %s: %d frames, %d evaluations, IoU %.4f -> %.4f, %.1f s; ",
                TerminationName(termination), frames, evaluations, initial_iou, final_iou, seconds);
  return buf + shape.BriefReport();
}

namespace {

// The silhouettes the search compares against: cameras and masks at 1/downsample, and the
// number of (frame, camera) pairs with a non-empty silhouette.
struct SmallSilhouettes {
  std::vector<Camera> cameras;
  std::vector<std::vector<cv::Mat>> masks;  // [frame][camera]; empty where skipped
  int used = 0;
};

// Checks the masks and poses against the cameras and the pose space and downsamples the
// masks; false with `error` (no prefix) naming the frame or camera on a mismatch.
bool DownsampleSilhouettes(const std::vector<Camera>& cameras,
                           const std::vector<std::vector<cv::Mat>>& masks,
                           const std::vector<Eigen::VectorXd>& poses, const PoseSpace& space,
                           int downsample, SmallSilhouettes* out, std::string* error) {
  const int nf = static_cast<int>(masks.size()), nc = static_cast<int>(cameras.size());
  for (const Camera& c : cameras) out->cameras.push_back(Downsampled(c, downsample));
  out->masks.assign(nf, std::vector<cv::Mat>(nc));
  for (int f = 0; f < nf; ++f) {
    if (static_cast<int>(masks[f].size()) != nc) {
      *error = "frame " + std::to_string(f) + " has " + std::to_string(masks[f].size()) +
               " masks for " + std::to_string(nc) + " cameras";
      return false;
    }
    if (poses[f].size() != space.num_dofs()) {
      *error = "frame " + std::to_string(f) + ": pose has the wrong number of parameters";
      return false;
    }
    for (int c = 0; c < nc; ++c) {
      const cv::Mat& m = masks[f][c];
      if (m.empty() || cv::countNonZero(m) == 0) continue;
      if (m.type() != CV_8U || m.cols != cameras[c].image_width ||
          m.rows != cameras[c].image_height) {
        *error = "frame " + std::to_string(f) + ", " + cameras[c].name +
                 ": mask size or type differs from the camera";
        return false;
      }
      const Camera& small = out->cameras[c];
      out->masks[f][c] = DownsampledMask(m, downsample, small.image_width, small.image_height);
      ++out->used;
    }
  }
  return true;
}

// Mean IoU of a shaped body over every used (frame, camera) pair, the poses fixed; counts its
// evaluations.
class ShapeObjective {
 public:
  ShapeObjective(const SkinnedMesh& body, const PoseSpace& space, const SmallSilhouettes& small,
                 const std::vector<Eigen::VectorXd>* poses, int threads)
      : body_(body), space_(space), small_(small), poses_(poses), threads_(threads) {}

  double operator()(const ShapeParams& shape) {
    const SkinnedMesh shaped = ApplyShape(body_, shape);
    const int nf = static_cast<int>(small_.masks.size());
    const int nc = static_cast<int>(small_.cameras.size());
    std::vector<double> per_cam(nc, 0.0);
    std::vector<Eigen::MatrixX3d> V(nf);
    for (int f = 0; f < nf; ++f) V[f] = SkinVertices(shaped, space_.ToPose((*poses_)[f]));
    auto work = [&](int c) {
      cv::Mat model;
      for (int f = 0; f < nf; ++f) {
        if (small_.masks[f][c].empty()) continue;
        RasterizeSilhouette(small_.cameras[c], V[f], shaped.mesh.F, RasterOptions(), &model);
        per_cam[c] += MaskIoU(model > 0, small_.masks[f][c]);
      }
    };
    ParallelForStrided(nc, threads_, work);
    double s = 0;
    for (double v : per_cam) s += v;
    ++evaluations_;
    return s / small_.used;
  }

  int evaluations() const { return evaluations_; }

 private:
  const SkinnedMesh& body_;
  const PoseSpace& space_;
  const SmallSilhouettes& small_;
  const std::vector<Eigen::VectorXd>* poses_;
  int threads_;
  int evaluations_ = 0;
};

// The shape the poses are re-fitted with: the last search's change extrapolated by
// `refit_overshoot`, within [min_scale, max_scale].
ShapeParams OvershotShape(const ShapeParams& shape, const ShapeParams& round_start,
                          const ShapeAdaptOptions& options) {
  ShapeParams refit_shape = shape;
  for (int g = 0; g < kNumShapeGroups; ++g) {
    const double v = GetShapeGroup(g, shape), v0 = GetShapeGroup(g, round_start);
    SetShapeGroup(
        g, std::clamp(v + options.refit_overshoot * (v - v0), options.min_scale, options.max_scale),
        &refit_shape);
  }
  return refit_shape;
}

// Coordinate search from `*shape` (IoU `*best`): each group up or down by the step, the first
// improvement kept, the step halved from `first_step` to min_step when no group improves.
// Returns true when the objective reached `evaluation_limit` evaluations first.
bool CoordinateSearch(ShapeObjective& objective, double first_step, int evaluation_limit,
                      const ShapeAdaptOptions& options, ShapeParams* shape, double* best) {
  bool hit_limit = false;
  for (double step = first_step; step >= options.min_step && !hit_limit; step /= 2) {
    bool improved = true;
    while (improved && !hit_limit) {
      improved = false;
      for (int g = 0; g < kNumShapeGroups && !hit_limit; ++g) {
        const double v = GetShapeGroup(g, *shape);
        for (double dir : {+1.0, -1.0}) {
          const double w = std::clamp(v + dir * step, options.min_scale, options.max_scale);
          if (w == v) continue;
          ShapeParams trial = *shape;
          SetShapeGroup(g, w, &trial);
          const double iou = objective(trial);
          if (iou > *best + 1e-6) {
            *best = iou;
            *shape = trial;
            improved = true;
            break;
          }
        }
        if (objective.evaluations() >= evaluation_limit) hit_limit = true;
      }
    }
  }
  return hit_limit;
}

}  // namespace

bool AdaptShape(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                const std::vector<std::vector<cv::Mat>>& masks, std::vector<Eigen::VectorXd>* poses,
                const ShapeAdaptOptions& options, ShapeAdaptSummary* summary, std::string* error) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  const int nf = static_cast<int>(masks.size());
  auto fail = [&](const std::string& what) {
    if (error) *error = "AdaptShape: " + what;
    return false;
  };
  if (nf == 0) return fail("no frames");
  if (static_cast<int>(poses->size()) != nf)
    return fail(std::to_string(poses->size()) + " poses for " + std::to_string(nf) + " frames");
  const PoseSpace space = PoseSpace::Standard(body.skeleton);
  SmallSilhouettes small;
  std::string why;
  if (!DownsampleSilhouettes(cameras, masks, *poses, space, options.downsample, &small, &why))
    return fail(why);
  if (small.used == 0) return fail("no usable silhouette in any frame");

  ShapeObjective mean_iou(body, space, small, poses, options.threads);
  ShapeAdaptSummary sum;
  ShapeParams shape;
  sum.initial_iou = mean_iou(shape);
  double best = sum.initial_iou;
  bool hit_limit = false;
  ShapeParams round_start;  // the shape at the start of the last search
  // Rounds need not improve (the re-fit overshoots): the best (shape, poses) is kept.
  ShapeParams best_shape = shape;
  std::vector<Eigen::VectorXd> best_poses = *poses;
  double best_overall = best;
  for (int round = 0; round <= options.refit_rounds; ++round) {
    if (round > 0) {
      // The poses fitted with the template compensate for its shape (pointed feet reach for
      // longer legs), and a search with them fixed undoes only part of the shape difference;
      // the poses are therefore re-fitted with the last change extrapolated.
      RefitPoses(ApplyShape(body, OvershotShape(shape, round_start, options)), cameras, masks,
                 options.tracker, poses);
      best = mean_iou(shape);
    }
    round_start = shape;
    // Later rounds start from the last shape: a smaller first step suffices.
    const double first_step = round == 0 ? options.initial_step : options.initial_step / 4;
    // After the evaluation limit the remaining rounds still re-fit the poses, without a search.
    const int limit = mean_iou.evaluations() + options.max_evaluations;
    if (!hit_limit)
      hit_limit = CoordinateSearch(mean_iou, first_step, limit, options, &shape, &best);
    if (best > best_overall) {
      best_overall = best;
      best_shape = shape;
      best_poses = *poses;
    }
  }
  *poses = best_poses;
  sum.termination =
      hit_limit ? ShapeAdaptTermination::kEvaluationLimit : ShapeAdaptTermination::kConverged;
  sum.shape = best_shape;
  sum.frames = nf;
  sum.evaluations = mean_iou.evaluations();
  sum.final_iou = best_overall;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (summary) *summary = sum;
  return true;
}

}  // namespace mvcap
