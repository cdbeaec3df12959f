#include "texture/texel_map.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace mvcap {
namespace {

/// Barycentrics (b0, b1, b2) of p in triangle (a, b, c); false for a degenerate triangle.
bool Barycentric(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                 const Eigen::Vector2d& p, Eigen::Vector3d* bary) {
  const Eigen::Vector2d e1 = b - a, e2 = c - a, d = p - a;
  const double det = e1.x() * e2.y() - e1.y() * e2.x();
  if (std::abs(det) < 1e-14) return false;
  const double b1 = (d.x() * e2.y() - d.y() * e2.x()) / det;
  const double b2 = (e1.x() * d.y() - e1.y() * d.x()) / det;
  *bary = Eigen::Vector3d(1 - b1 - b2, b1, b2);
  return true;
}

/// Closest point of triangle (a, b, c) to p, as barycentrics; returns the distance.
double ClosestBarycentric(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                          const Eigen::Vector2d& c, const Eigen::Vector2d& p,
                          Eigen::Vector3d* bary) {
  Eigen::Vector3d inside;
  if (Barycentric(a, b, c, p, &inside) && inside.minCoeff() >= 0) {
    *bary = inside;
    return 0;
  }
  const Eigen::Vector2d v[3] = {a, b, c};
  double best = 1e300;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d s = v[k], e = v[(k + 1) % 3];
    const double len2 = (e - s).squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - s).dot(e - s) / len2, 0.0, 1.0) : 0.0;
    const double dist = (s + t * (e - s) - p).norm();
    if (dist < best) {
      best = dist;
      *bary = Eigen::Vector3d::Zero();
      (*bary)[k] = 1 - t;
      (*bary)[(k + 1) % 3] = t;
    }
  }
  return best;
}

}  // namespace

TexelMap BuildTexelMap(const Atlas& atlas, int num_faces, double ring_texels) {
  atlas.Check(num_faces);
  TexelMap map;
  map.width = atlas.width, map.height = atlas.height;
  map.index = cv::Mat(atlas.height, atlas.width, CV_32S, cv::Scalar(-1));
  cv::Mat ring_dist(atlas.height, atlas.width, CV_32F, cv::Scalar(1e30f));
  cv::Mat ring_face(atlas.height, atlas.width, CV_32S, cv::Scalar(-1));
  cv::Mat ring_bary(atlas.height, atlas.width, CV_32FC2, cv::Scalar(0, 0));
  for (int f = 0; f < num_faces; ++f) {
    const Eigen::Vector2d a = atlas.uv.row(atlas.F_uv(f, 0)), b = atlas.uv.row(atlas.F_uv(f, 1)),
                          c = atlas.uv.row(atlas.F_uv(f, 2));
    const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const int x0 = std::max(0, static_cast<int>(std::floor(lo.x() - ring_texels)));
    const int y0 = std::max(0, static_cast<int>(std::floor(lo.y() - ring_texels)));
    const int x1 = std::min(atlas.width - 1, static_cast<int>(std::ceil(hi.x() + ring_texels)));
    const int y1 = std::min(atlas.height - 1, static_cast<int>(std::ceil(hi.y() + ring_texels)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        Eigen::Vector3d bary;
        const double dist = ClosestBarycentric(a, b, c, Eigen::Vector2d(x, y), &bary);
        if (dist == 0) {
          int& idx = map.index.at<int>(y, x);
          if (idx >= 0) continue;
          idx = map.size();
          map.texel.push_back(y * atlas.width + x);
          map.face.push_back(f);
          map.b1.push_back(bary[1]);
          map.b2.push_back(bary[2]);
        } else if (dist <= ring_texels && dist < ring_dist.at<float>(y, x)) {
          ring_dist.at<float>(y, x) = dist;
          ring_face.at<int>(y, x) = f;
          ring_bary.at<cv::Vec2f>(y, x) = cv::Vec2f(bary[1], bary[2]);
        }
      }
  }
  map.num_interior = map.size();
  for (int y = 0; y < atlas.height; ++y)
    for (int x = 0; x < atlas.width; ++x) {
      if (map.index.at<int>(y, x) >= 0 || ring_face.at<int>(y, x) < 0) continue;
      map.index.at<int>(y, x) = map.size();
      map.texel.push_back(y * atlas.width + x);
      map.face.push_back(ring_face.at<int>(y, x));
      map.b1.push_back(ring_bary.at<cv::Vec2f>(y, x)[0]);
      map.b2.push_back(ring_bary.at<cv::Vec2f>(y, x)[1]);
    }
  return map;
}

PaddingPlan BuildPaddingPlan(const TexelMap& map, double radius_texels) {
  cv::Mat empty(map.height, map.width, CV_8U);
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x)
      empty.at<uint8_t>(y, x) = map.index.at<int>(y, x) < 0 ? 255 : 0;
  cv::Mat dist, labels;
  cv::distanceTransform(empty, dist, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  // Each mapped texel (a zero of `empty`) carries its own label.
  std::vector<int32_t> label_to_index(map.size() + 2, -1);
  for (int i = 0; i < map.size(); ++i) {
    const int l = labels.at<int>(map.texel[i] / map.width, map.texel[i] % map.width);
    if (l >= static_cast<int>(label_to_index.size())) label_to_index.resize(l + 1, -1);
    label_to_index[l] = i;
  }
  PaddingPlan plan;
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x) {
      if (!empty.at<uint8_t>(y, x) || dist.at<float>(y, x) > radius_texels) continue;
      const int l = labels.at<int>(y, x);
      if (l < 0 || l >= static_cast<int>(label_to_index.size()) || label_to_index[l] < 0) continue;
      plan.target.push_back(y * map.width + x);
      plan.source.push_back(label_to_index[l]);
    }
  return plan;
}

int FillUntextured(const TexelMap& map, const std::vector<float>& weight,
                   std::vector<Eigen::Vector3f>* bgr) {
  if (static_cast<int>(weight.size()) != map.size() || static_cast<int>(bgr->size()) != map.size())
    throw std::invalid_argument("FillUntextured: one weight and colour per mapped texel expected");
  cv::Mat not_source(map.height, map.width, CV_8U, cv::Scalar(255));
  int sources = 0;
  for (int i = 0; i < map.size(); ++i)
    if (weight[i] > 0)
      not_source.at<uint8_t>(map.texel[i] / map.width, map.texel[i] % map.width) = 0, ++sources;
  if (sources == 0 || sources == map.size()) return 0;
  cv::Mat dist, labels;
  cv::distanceTransform(not_source, dist, labels, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  std::vector<int32_t> label_to_index;
  for (int i = 0; i < map.size(); ++i) {
    if (!(weight[i] > 0)) continue;
    const int l = labels.at<int>(map.texel[i] / map.width, map.texel[i] % map.width);
    if (l >= static_cast<int>(label_to_index.size())) label_to_index.resize(l + 1, -1);
    label_to_index[l] = i;
  }
  int filled = 0;
  for (int i = 0; i < map.size(); ++i) {
    if (weight[i] > 0) continue;
    const int l = labels.at<int>(map.texel[i] / map.width, map.texel[i] % map.width);
    if (l < 0 || l >= static_cast<int>(label_to_index.size()) || label_to_index[l] < 0) continue;
    (*bgr)[i] = (*bgr)[label_to_index[l]];
    ++filled;
  }
  return filled;
}

void PaintAtlas(const TexelMap& map, const PaddingPlan& plan, const std::vector<cv::Vec3b>& colours,
                const cv::Vec3b& background, cv::Mat* atlas) {
  if (static_cast<int>(colours.size()) != map.size())
    throw std::invalid_argument("PaintAtlas: one colour per mapped texel expected");
  atlas->create(map.height, map.width, CV_8UC3);
  atlas->setTo(cv::Scalar(background[0], background[1], background[2]));
  cv::Vec3b* px = atlas->ptr<cv::Vec3b>();
  for (int i = 0; i < map.size(); ++i) px[map.texel[i]] = colours[i];
  for (size_t k = 0; k < plan.target.size(); ++k) px[plan.target[k]] = colours[plan.source[k]];
}

}  // namespace mvcap
