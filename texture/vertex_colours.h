#pragma once
/// Per-vertex colours of a textured mesh, and the PLY file that carries them
/// (`mvcap texture --vertex-colours`).

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "texture/atlas.h"

namespace mvcap {

/// The colour of every mesh vertex (#V, BGR): the mean over the vertex's face corners of the
/// atlas image (CV_8UC3, atlas.width x atlas.height) looked up bilinearly at the corner's UV.
/// Vertices of no face get black. Throws std::invalid_argument when the atlas or the image do
/// not match F.
std::vector<cv::Vec3b> VertexColoursFromAtlas(int num_vertices, const Eigen::MatrixX3i& F,
                                              const Atlas& atlas, const cv::Mat& atlas_image);

/// Writes a binary little-endian PLY with float x, y, z, uchar red, green, blue per vertex
/// (`bgr` one per row of V) and the triangles F, through a temporary file renamed into place.
/// False with one line naming the file on failure; throws std::invalid_argument when `bgr` does
/// not have one colour per vertex.
bool WriteVertexColourPly(const std::string& path, const Eigen::MatrixX3d& V,
                          const Eigen::MatrixX3i& F, const std::vector<cv::Vec3b>& bgr,
                          std::string* error);

}  // namespace mvcap
