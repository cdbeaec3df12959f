#pragma once
/// Writing textured meshes: binary glTF (.glb) with the atlas as baseColorTexture and
/// KHR_materials_unlit, and OBJ + MTL + PNG.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "texture/atlas.h"

namespace mvcap {

/// Writes a .glb: one mesh (positions through deform/gltf_axes.h's GltfFromWorld, TEXCOORD_0
/// from the atlas, vertices split where a mesh vertex has several UVs), one unlit material whose
/// baseColorTexture is `atlas_image` (CV_8UC3 BGR, embedded as PNG). Through a temporary file
/// renamed into place; false + one line naming the file on failure.
/// With `frames` (each #V x 3, the same mesh per frame) and `times_s` (one per frame), the mesh
/// also carries one morph target per frame and an animation that shows frame t at times_s[t]
/// (one-hot weights, as `mvcap animate --format glb` writes).
bool WriteTexturedGlb(const std::string& path, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                      const Atlas& atlas, const cv::Mat& atlas_image,
                      const std::vector<Eigen::MatrixX3d>& frames,
                      const std::vector<double>& times_s, std::string* error);

/// Writes `obj_path`, the MTL beside it (same stem, .mtl) and the atlas PNG (same stem, .png),
/// each through a temporary file (the PNG by calibration/calibration_report.h's WriteImageAtomic).
/// World coordinates (z up, metres); vt = ((x + 0.5) / width, 1 - (y + 0.5) / height).
bool WriteTexturedObj(const std::string& obj_path, const Eigen::MatrixX3d& V,
                      const Eigen::MatrixX3i& F, const Atlas& atlas, const cv::Mat& atlas_image,
                      std::string* error);

}  // namespace mvcap
