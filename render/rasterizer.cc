#include "render/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "calibration/distortion.h"

namespace mvcap {
namespace {

constexpr int kSubpixelBits = 8;
constexpr int64_t kOne = int64_t{1} << kSubpixelBits;  // one pixel in fixed point
constexpr double kGuardBandPx = double(1 << 20);

int64_t FloorDiv(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  if (a % b != 0 && a < 0) --q;
  return q;
}
int64_t CeilDiv(int64_t a, int64_t b) { return -FloorDiv(-a, b); }

struct ProjectedVertex {
  int64_t x = 0, y = 0;  // fixed point, 1/256 px
  double inv_z = 0;      // 1 / z_in_cam
  bool ok = false;
};

void ProjectVertices(const Camera& camera, const Eigen::MatrixX3d& V, double near_m,
                     std::vector<ProjectedVertex>* out) {
  const Eigen::Matrix3d R = camera.cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d t = camera.cam_from_world.translation;
  const double intr[4] = {camera.fx(), camera.fy(), camera.cx(), camera.cy()};
  const int num_dist = static_cast<int>(camera.dist.size());
  out->resize(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    ProjectedVertex& pv = (*out)[i];
    const Eigen::Vector3d x_in_cam = R * V.row(i).transpose() + t;
    pv.ok = false;
    if (!(x_in_cam.z() >= near_m) || !std::isfinite(x_in_cam.z())) continue;
    double px[2];
    ProjectInCam(intr, camera.dist.data(), num_dist, x_in_cam.data(), px);
    if (!(std::abs(px[0]) < kGuardBandPx) || !(std::abs(px[1]) < kGuardBandPx)) continue;
    pv.x = std::llround(px[0] * kOne);
    pv.y = std::llround(px[1] * kOne);
    pv.inv_z = 1.0 / x_in_cam.z();
    pv.ok = true;
  }
}

// Twice the signed area of (a, b, p) in fixed point squared.
inline int64_t EdgeFunction(const ProjectedVertex& a, const ProjectedVertex& b, int64_t px,
                            int64_t py) {
  return (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
}

// Top-left rule for an edge a -> b of a triangle with positive EdgeFunction inside (image y down):
// a top edge is horizontal with the interior below (dx > 0), a left edge goes up (dy < 0).
inline bool IsTopLeft(const ProjectedVertex& a, const ProjectedVertex& b) {
  const int64_t dx = b.x - a.x, dy = b.y - a.y;
  return dy < 0 || (dy == 0 && dx > 0);
}

// Calls pixel(f, x, y, w0, w1, w2, inv_area) for every pixel centre covered by face f, where w_k
// is the (integer) edge weight of the face's k-th vertex in F order and
// inv_area = 1 / (w0 + w1 + w2).
template <typename PixelFn>
void RasterTriangles(const std::vector<ProjectedVertex>& pv, const Eigen::MatrixX3i& F, int width,
                     int height, bool cull_back_faces, PixelFn&& pixel) {
  const Eigen::Index num_faces = F.rows();
  for (Eigen::Index f = 0; f < num_faces; ++f) {
    const int i0 = F(f, 0), i1 = F(f, 1), i2 = F(f, 2);
    const ProjectedVertex& v0 = pv[i0];
    const ProjectedVertex& v1 = pv[i1];
    const ProjectedVertex& v2 = pv[i2];
    if (!v0.ok || !v1.ok || !v2.ok) continue;
    // Pixel-centre bounding box first: most small triangles cover no centre at all.
    const int64_t min_x = std::min(v0.x, std::min(v1.x, v2.x));
    const int64_t max_x = std::max(v0.x, std::max(v1.x, v2.x));
    const int64_t min_y = std::min(v0.y, std::min(v1.y, v2.y));
    const int64_t max_y = std::max(v0.y, std::max(v1.y, v2.y));
    const int64_t x_begin = std::max<int64_t>(0, CeilDiv(min_x, kOne));
    const int64_t x_end = std::min<int64_t>(width - 1, FloorDiv(max_x, kOne));
    const int64_t y_begin = std::max<int64_t>(0, CeilDiv(min_y, kOne));
    const int64_t y_end = std::min<int64_t>(height - 1, FloorDiv(max_y, kOne));
    if (x_begin > x_end || y_begin > y_end) continue;

    int64_t area = EdgeFunction(v0, v1, v2.x, v2.y);
    if (area == 0) continue;
    // A face counter-clockwise seen from outside projects with area < 0 (image y down) when it
    // faces the camera.
    if (cull_back_faces && area > 0) continue;
    const bool swapped = area < 0;
    const ProjectedVertex& a = v0;
    const ProjectedVertex& b = swapped ? v2 : v1;
    const ProjectedVertex& c = swapped ? v1 : v2;
    if (swapped) area = -area;
    const double inv_area = 1.0 / static_cast<double>(area);

    // Edge k is opposite vertex k: (b, c) weighs a, (c, a) weighs b, (a, b) weighs c.
    const ProjectedVertex* ep[3] = {&b, &c, &a};
    const ProjectedVertex* eq[3] = {&c, &a, &b};
    int64_t row_start[3], step_x[3], step_y[3], unbias[3];
    for (int k = 0; k < 3; ++k) {
      const ProjectedVertex& p = *ep[k];
      const ProjectedVertex& q = *eq[k];
      step_x[k] = -(q.y - p.y) * kOne;
      step_y[k] = (q.x - p.x) * kOne;
      // The bias makes "w >= 0" mean "inside, or on a top-left edge".
      unbias[k] = IsTopLeft(p, q) ? 0 : 1;
      row_start[k] = EdgeFunction(p, q, x_begin * kOne, y_begin * kOne) - unbias[k];
    }
    for (int64_t y = y_begin; y <= y_end; ++y) {
      int64_t w[3] = {row_start[0], row_start[1], row_start[2]};
      for (int64_t x = x_begin; x <= x_end; ++x) {
        if ((w[0] | w[1] | w[2]) >= 0) {
          // Undo the bias to get exact weights (a biased weight is -1 only off the triangle).
          int64_t wa = w[0] + unbias[0];
          int64_t wb = w[1] + unbias[1];
          int64_t wc = w[2] + unbias[2];
          if (swapped) std::swap(wb, wc);
          pixel(f, static_cast<int>(x), static_cast<int>(y), wa, wb, wc, inv_area);
        }
        w[0] += step_x[0];
        w[1] += step_x[1];
        w[2] += step_x[2];
      }
      row_start[0] += step_y[0];
      row_start[1] += step_y[1];
      row_start[2] += step_y[2];
    }
  }
}

// (Re)allocates a continuous buffer (a non-continuous ROI passed in is replaced).
void CreateContinuous(cv::Mat* m, int rows, int cols, int type) {
  if (!m->isContinuous()) m->release();
  m->create(rows, cols, type);
}

void CheckMesh(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  if (F.rows() == 0) return;
  if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows())
    throw std::invalid_argument(
        "Rasterize: face index out of range (#V = " + std::to_string(V.rows()) + ")");
}

}  // namespace

void RasterOptions::Check() const {
  if (!(near_m > 0) || !std::isfinite(near_m))
    throw std::invalid_argument("RasterOptions: near_m must be positive and finite");
}

void Rasterize(const Camera& camera, const Eigen::MatrixX3d& V_in_world, const Eigen::MatrixX3i& F,
               const Eigen::VectorXi& face_labels, const RasterOptions& options,
               RasterBuffers* out) {
  options.Check();
  camera.Check();
  CheckMesh(V_in_world, F);
  if (out == nullptr) throw std::invalid_argument("Rasterize: out is null");
  const bool with_labels = face_labels.size() > 0;
  if (with_labels) {
    if (face_labels.size() != F.rows())
      throw std::invalid_argument("Rasterize: face_labels must have #F entries");
    if (F.rows() > 0 && (face_labels.minCoeff() < -1 || face_labels.maxCoeff() > 32767))
      throw std::invalid_argument("Rasterize: face_labels must lie in [-1, 32767]");
  }
  const int width = camera.image_width, height = camera.image_height;
  CreateContinuous(&out->depth, height, width, CV_32F);
  out->depth.setTo(std::numeric_limits<float>::infinity());
  CreateContinuous(&out->triangle_id, height, width, CV_32S);
  out->triangle_id.setTo(-1);
  CreateContinuous(&out->barycentric, height, width, CV_32FC2);
  out->barycentric.setTo(0);
  if (with_labels) {
    CreateContinuous(&out->label, height, width, CV_16S);
    out->label.setTo(-1);
  } else {
    out->label.release();
  }

  std::vector<ProjectedVertex> pv;
  ProjectVertices(camera, V_in_world, options.near_m, &pv);
  float* depth = out->depth.ptr<float>();
  int32_t* tri = out->triangle_id.ptr<int32_t>();
  float* bary = out->barycentric.ptr<float>();
  RasterTriangles(
      pv, F, width, height, options.cull_back_faces,
      [&](Eigen::Index f, int x, int y, int64_t w0, int64_t w1, int64_t w2, double inv_area) {
        const double p0 = static_cast<double>(w0) * inv_area * pv[F(f, 0)].inv_z;
        const double p1 = static_cast<double>(w1) * inv_area * pv[F(f, 1)].inv_z;
        const double p2 = static_cast<double>(w2) * inv_area * pv[F(f, 2)].inv_z;
        const double inv_z = p0 + p1 + p2;
        const double z = 1.0 / inv_z;
        const size_t i = static_cast<size_t>(y) * width + x;
        const float zf = static_cast<float>(z);
        if (!(zf < depth[i])) return;
        depth[i] = zf;
        tri[i] = static_cast<int32_t>(f);
        bary[2 * i] = static_cast<float>(p1 * z);
        bary[2 * i + 1] = static_cast<float>(p2 * z);
      });
  if (with_labels) {
    int16_t* label = out->label.ptr<int16_t>();
    const size_t n = static_cast<size_t>(width) * height;
    for (size_t i = 0; i < n; ++i)
      if (tri[i] >= 0) label[i] = static_cast<int16_t>(face_labels[tri[i]]);
  }
}

void RasterizeSilhouette(const Camera& camera, const Eigen::MatrixX3d& V_in_world,
                         const Eigen::MatrixX3i& F, const RasterOptions& options, cv::Mat* mask) {
  options.Check();
  camera.Check();
  CheckMesh(V_in_world, F);
  if (mask == nullptr) throw std::invalid_argument("RasterizeSilhouette: mask is null");
  const int width = camera.image_width, height = camera.image_height;
  CreateContinuous(mask, height, width, CV_8U);
  mask->setTo(0);
  std::vector<ProjectedVertex> pv;
  ProjectVertices(camera, V_in_world, options.near_m, &pv);
  uint8_t* m = mask->ptr<uint8_t>();
  RasterTriangles(pv, F, width, height, options.cull_back_faces,
                  [&](Eigen::Index, int x, int y, int64_t, int64_t, int64_t, double) {
                    m[static_cast<size_t>(y) * width + x] = 255;
                  });
}

cv::Mat InterpolateVertexAttribute(const RasterBuffers& buffers, const Eigen::MatrixX3i& F,
                                   const Eigen::MatrixXd& A) {
  const int channels = static_cast<int>(A.cols());
  if (channels < 1 || channels > 4)
    throw std::invalid_argument("InterpolateVertexAttribute: A must have 1 to 4 columns");
  if (buffers.triangle_id.type() != CV_32S || buffers.barycentric.type() != CV_32FC2 ||
      buffers.triangle_id.size() != buffers.barycentric.size() ||
      !buffers.triangle_id.isContinuous() || !buffers.barycentric.isContinuous())
    throw std::invalid_argument("InterpolateVertexAttribute: buffers do not come from Rasterize");
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= A.rows()))
    throw std::invalid_argument("InterpolateVertexAttribute: A has fewer rows than F indexes");
  cv::Mat out(buffers.triangle_id.size(), CV_32FC(channels), cv::Scalar::all(0));
  const int n = buffers.triangle_id.rows * buffers.triangle_id.cols;
  const int32_t* tri = buffers.triangle_id.ptr<int32_t>();
  const float* bary = buffers.barycentric.ptr<float>();
  float* o = out.ptr<float>();
  for (int i = 0; i < n; ++i) {
    const int f = tri[i];
    if (f < 0) continue;
    if (f >= F.rows())
      throw std::invalid_argument("InterpolateVertexAttribute: triangle id beyond #F");
    const double b1 = bary[2 * i], b2 = bary[2 * i + 1], b0 = 1.0 - b1 - b2;
    for (int c = 0; c < channels; ++c)
      o[i * channels + c] =
          static_cast<float>(b0 * A(F(f, 0), c) + b1 * A(F(f, 1), c) + b2 * A(F(f, 2), c));
  }
  return out;
}

}  // namespace mvcap
