#include "texture/vertex_colours.h"

#include <cstring>
#include <stdexcept>

#include "core/atomic_file.h"
#include "texture/camera_view.h"

namespace mvcap {
namespace {

template <typename T>
void Append(std::string* bytes, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  bytes->append(raw, sizeof(T));
}

}  // namespace

std::vector<cv::Vec3b> VertexColoursFromAtlas(int num_vertices, const Eigen::MatrixX3i& F,
                                              const Atlas& atlas, const cv::Mat& atlas_image) {
  atlas.Check(F.rows());
  if (atlas_image.type() != CV_8UC3 || atlas_image.cols != atlas.width ||
      atlas_image.rows != atlas.height)
    throw std::invalid_argument("VertexColoursFromAtlas: atlas image does not match the atlas");
  std::vector<Eigen::Vector3f> sum(num_vertices, Eigen::Vector3f::Zero());
  std::vector<int> count(num_vertices, 0);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      if (v < 0 || v >= num_vertices)
        throw std::invalid_argument("VertexColoursFromAtlas: face index out of range");
      const Eigen::Vector2d uv = atlas.uv.row(atlas.F_uv(f, k));
      sum[v] += Bilinear(atlas_image, static_cast<float>(uv.x()), static_cast<float>(uv.y()));
      ++count[v];
    }
  std::vector<cv::Vec3b> out(num_vertices, cv::Vec3b(0, 0, 0));
  for (int v = 0; v < num_vertices; ++v)
    if (count[v] > 0)
      for (int ch = 0; ch < 3; ++ch) out[v][ch] = cv::saturate_cast<uint8_t>(sum[v][ch] / count[v]);
  return out;
}

bool WriteVertexColourPly(const std::string& path, const Eigen::MatrixX3d& V,
                          const Eigen::MatrixX3i& F, const std::vector<cv::Vec3b>& bgr,
                          std::string* error) {
  if (static_cast<Eigen::Index>(bgr.size()) != V.rows())
    throw std::invalid_argument("WriteVertexColourPly: one colour per vertex expected");
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(V.rows()) +
      "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nelement face " +
      std::to_string(F.rows()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  bytes.reserve(bytes.size() + V.rows() * 15 + F.rows() * 13);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) Append<float>(&bytes, static_cast<float>(V(i, k)));
    for (int ch : {2, 1, 0}) Append<uint8_t>(&bytes, bgr[i][ch]);
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Append<uint8_t>(&bytes, 3);
    for (int k = 0; k < 3; ++k) Append<int32_t>(&bytes, F(f, k));
  }
  return WriteFileAtomic(path, bytes, error);
}

}  // namespace mvcap
