#include "texture/atlas.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "deform/obj_file.h"
#include "texture/face_adjacency.h"

namespace mvcap {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d FaceNormal(const TriMesh& m, int f) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  return (b - a).cross(c - a);  // length = 2 * area
}

std::vector<Eigen::Vector3d> DefaultDirections() {
  std::vector<Eigen::Vector3d> d = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                    {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) d.push_back(Eigen::Vector3d(sx, sy, 0).normalized());
  return d;
}

/// Labels every face with its most aligned direction, then moves faces of tiny charts to a
/// neighbouring chart's direction when that stays within the merge angle.
std::vector<int> AssignDirections(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& dirs,
                                  const Eigen::MatrixX3i& nbr, const AtlasOptions& o) {
  const int nf = mesh.F.rows();
  std::vector<Eigen::Vector3d> normals(nf);
  std::vector<int> label(nf, 0);
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d n = FaceNormal(mesh, f);
    normals[f] = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::UnitZ();
    double best = -2;
    for (size_t d = 0; d < dirs.size(); ++d)
      if (normals[f].dot(dirs[d]) > best) best = normals[f].dot(dirs[d]), label[f] = d;
  }
  const double min_cos = std::cos(o.max_merge_angle_deg * kPi / 180.0);
  for (int round = 0; round < 3; ++round) {
    // Component sizes for the current labels.
    std::vector<int> comp(nf, -1), size;
    for (int s = 0; s < nf; ++s) {
      if (comp[s] >= 0) continue;
      const int id = size.size();
      size.push_back(0);
      std::vector<int> stack = {s};
      comp[s] = id;
      while (!stack.empty()) {
        const int f = stack.back();
        stack.pop_back();
        ++size[id];
        for (int k = 0; k < 3; ++k) {
          const int g = nbr(f, k);
          if (g >= 0 && comp[g] < 0 && label[g] == label[f]) comp[g] = id, stack.push_back(g);
        }
      }
    }
    bool changed = false;
    for (int f = 0; f < nf; ++f) {
      if (size[comp[f]] >= o.min_chart_faces) continue;
      int best_label = -1, best_size = size[comp[f]];
      for (int k = 0; k < 3; ++k) {
        const int g = nbr(f, k);
        if (g < 0 || label[g] == label[f] || size[comp[g]] <= best_size) continue;
        if (normals[f].dot(dirs[label[g]]) < min_cos) continue;
        best_label = label[g], best_size = size[comp[g]];
      }
      if (best_label >= 0) label[f] = best_label, changed = true;
    }
    if (!changed) break;
  }
  return label;
}

/// Connected components of faces with equal labels: chart index per face.
std::vector<int> Components(const std::vector<int>& label, const Eigen::MatrixX3i& nbr,
                            int* count) {
  const int nf = label.size();
  std::vector<int> comp(nf, -1);
  int id = 0;
  for (int s = 0; s < nf; ++s) {
    if (comp[s] >= 0) continue;
    std::vector<int> stack = {s};
    comp[s] = id;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int g = nbr(f, k);
        if (g >= 0 && comp[g] < 0 && label[g] == label[f]) comp[g] = id, stack.push_back(g);
      }
    }
    ++id;
  }
  *count = id;
  return comp;
}

struct Chart {
  std::vector<int> faces;
  std::vector<int> vertices;             // mesh vertex ids used by the chart
  std::vector<Eigen::Vector2d> plane_m;  // projected positions of `vertices`, metres
  Eigen::Vector2d lo, hi;                // bounding box, metres
};

/// Rows of charts, tallest first; returns false when they do not fit. Fills the offsets (texels).
bool Pack(const std::vector<Chart>& charts, const std::vector<int>& order, double scale, int size,
          int pad, std::vector<Eigen::Vector2d>* offset) {
  double x = pad, y = pad, row_h = 0;
  for (int i : order) {
    const Eigen::Vector2d ext = (charts[i].hi - charts[i].lo) * scale;
    const double w = std::ceil(ext.x()) + 1, h = std::ceil(ext.y()) + 1;
    if (x + w + pad > size) x = pad, y += row_h + pad, row_h = 0;
    if (x + w + pad > size || y + h + pad > size) return false;
    (*offset)[i] = Eigen::Vector2d(x, y);
    x += w + pad;
    row_h = std::max(row_h, h);
  }
  return true;
}

}  // namespace

void Atlas::Check(int num_faces) const {
  if (width <= 0 || height <= 0) throw std::invalid_argument("Atlas: empty size");
  if (F_uv.rows() != num_faces || face_chart.size() != num_faces)
    throw std::invalid_argument("Atlas: F_uv / face_chart do not have one row per face");
  if (F_uv.size() > 0 && (F_uv.minCoeff() < 0 || F_uv.maxCoeff() >= uv.rows()))
    throw std::invalid_argument("Atlas: F_uv index out of range");
  if (face_chart.size() > 0 && (face_chart.minCoeff() < 0 || face_chart.maxCoeff() >= num_charts))
    throw std::invalid_argument("Atlas: face_chart out of range");
}

void AtlasOptions::Check() const {
  if (size_texels < 16 || size_texels > 16384)
    throw std::invalid_argument("AtlasOptions: size_texels must be in [16, 16384]");
  if (padding_texels < 0) throw std::invalid_argument("AtlasOptions: negative padding_texels");
  if (min_chart_faces < 1) throw std::invalid_argument("AtlasOptions: min_chart_faces < 1");
  if (!(max_merge_angle_deg >= 0 && max_merge_angle_deg <= 90))
    throw std::invalid_argument("AtlasOptions: max_merge_angle_deg must be in [0, 90]");
}

std::string AtlasSummary::BriefReport() const {
  std::ostringstream s;
  s << num_charts << " charts, fill " << fill << ", density " << mean_density_texels_per_m
    << " texels/m (spread " << density_spread << "), stretch worst " << worst_stretch << " mean "
    << mean_stretch;
  if (degenerate_faces > 0) s << ", " << degenerate_faces << " degenerate UV faces";
  return s.str();
}

std::vector<Eigen::Vector3d> ChartDirectionsFromCameras(
    const std::vector<Eigen::Vector3d>& camera_centres, const Eigen::Vector3d& body_centre) {
  std::vector<Eigen::Vector3d> dirs;
  for (const Eigen::Vector3d& c : camera_centres) {
    Eigen::Vector3d d = c - body_centre;
    d.z() = 0;
    if (d.norm() < 1e-9) continue;
    dirs.push_back(d.normalized());
  }
  dirs.push_back(Eigen::Vector3d::UnitZ());
  dirs.push_back(-Eigen::Vector3d::UnitZ());
  return dirs;
}

Atlas BuildAtlas(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& directions_in,
                 const AtlasOptions& options) {
  options.Check();
  if (mesh.F.rows() == 0) throw std::invalid_argument("BuildAtlas: mesh has no faces");
  std::vector<Eigen::Vector3d> dirs = directions_in.empty() ? DefaultDirections() : directions_in;
  for (Eigen::Vector3d& d : dirs) {
    if (!(d.norm() > 0)) throw std::invalid_argument("BuildAtlas: zero direction");
    d.normalize();
  }
  const Eigen::MatrixX3i nbr = FaceAdjacency(mesh.F);
  const std::vector<int> label = AssignDirections(mesh, dirs, nbr, options);
  int num_charts = 0;
  const std::vector<int> comp = Components(label, nbr, &num_charts);

  std::vector<Chart> charts(num_charts);
  for (int f = 0; f < mesh.F.rows(); ++f) charts[comp[f]].faces.push_back(f);
  Atlas atlas;
  atlas.width = atlas.height = options.size_texels;
  atlas.num_charts = num_charts;
  atlas.face_chart.resize(mesh.F.rows());
  atlas.F_uv.resize(mesh.F.rows(), 3);
  std::vector<std::map<int, int>> local(num_charts);  // mesh vertex -> chart vertex
  double total_area = 0;
  for (int i = 0; i < num_charts; ++i) {
    Chart& ch = charts[i];
    const Eigen::Vector3d d = dirs[label[ch.faces[0]]];
    const Eigen::Vector3d helper =
        std::abs(d.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
    // Basis (u, v) with u x v = d, so the projection keeps faces counter-clockwise; v points down
    // the image (-z for horizontal directions) so charts appear upright in the atlas.
    const Eigen::Vector3d v_axis = -(helper - helper.dot(d) * d).normalized();
    const Eigen::Vector3d u_axis = v_axis.cross(d).normalized();
    ch.lo = Eigen::Vector2d::Constant(1e300);
    ch.hi = Eigen::Vector2d::Constant(-1e300);
    for (int f : ch.faces) {
      atlas.face_chart[f] = i;
      total_area += 0.5 * FaceNormal(mesh, f).norm();
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.F(f, k);
        auto [it, inserted] = local[i].emplace(v, static_cast<int>(ch.vertices.size()));
        if (inserted) {
          const Eigen::Vector3d x = mesh.V.row(v);
          const Eigen::Vector2d p(x.dot(u_axis), x.dot(v_axis));
          ch.vertices.push_back(v);
          ch.plane_m.push_back(p);
          ch.lo = ch.lo.cwiseMin(p);
          ch.hi = ch.hi.cwiseMax(p);
        }
      }
    }
  }
  // Largest uniform scale (texels per metre) at which the rows fit: bisection from the area bound.
  std::vector<int> order(num_charts);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return charts[a].hi.y() - charts[a].lo.y() > charts[b].hi.y() - charts[b].lo.y();
  });
  const int size = options.size_texels, pad = options.padding_texels;
  std::vector<Eigen::Vector2d> offset(num_charts);
  double lo = 0, hi = size / std::sqrt(std::max(total_area, 1e-12));
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (Pack(charts, order, mid, size, pad, &offset) ? lo : hi) = mid;
  }
  if (!(lo > 0) || !Pack(charts, order, lo, size, pad, &offset))
    throw std::invalid_argument("BuildAtlas: " + std::to_string(num_charts) +
                                " charts do not fit a " + std::to_string(size) +
                                " atlas with padding");
  int total_uv = 0;
  for (const Chart& ch : charts) total_uv += ch.vertices.size();
  atlas.uv.resize(total_uv, 2);
  std::vector<int> base(num_charts, 0);
  for (int i = 0, b = 0; i < num_charts; ++i) {
    base[i] = b;
    for (size_t k = 0; k < charts[i].vertices.size(); ++k)
      atlas.uv.row(b + k) = (offset[i] + (charts[i].plane_m[k] - charts[i].lo) * lo).transpose();
    b += charts[i].vertices.size();
  }
  for (int f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) atlas.F_uv(f, k) = base[comp[f]] + local[comp[f]].at(mesh.F(f, k));
  return atlas;
}

AtlasSummary SummarizeAtlas(const TriMesh& mesh, const Atlas& atlas) {
  atlas.Check(mesh.F.rows());
  AtlasSummary s;
  s.num_charts = atlas.num_charts;
  std::vector<double> chart_uv(atlas.num_charts, 0), chart_3d(atlas.num_charts, 0);
  double uv_total = 0, area_total = 0, stretch_sum = 0;
  for (int f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector2d p = atlas.uv.row(atlas.F_uv(f, 0)), q = atlas.uv.row(atlas.F_uv(f, 1)),
                          r = atlas.uv.row(atlas.F_uv(f, 2));
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector2d e1 = q - p, e2 = r - p;
    const double uv_area = 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
    chart_uv[atlas.face_chart[f]] += uv_area;
    chart_3d[atlas.face_chart[f]] += area;
    uv_total += uv_area;
    area_total += area;
    if (area <= 1e-15) continue;
    if (uv_area <= 1e-12) {
      ++s.degenerate_faces;
      continue;
    }
    // Jacobian of the map from the face's own orthonormal 2D frame to UV.
    const Eigen::Vector3d x_axis = (b - a).normalized();
    const Eigen::Vector3d y_axis = ((c - a) - (c - a).dot(x_axis) * x_axis).normalized();
    Eigen::Matrix2d P, U;
    P << (b - a).dot(x_axis), (c - a).dot(x_axis), (b - a).dot(y_axis), (c - a).dot(y_axis);
    U << e1.x(), e2.x(), e1.y(), e2.y();
    const Eigen::Matrix2d J = U * P.inverse();
    Eigen::JacobiSVD<Eigen::Matrix2d> svd(J);
    const double stretch = svd.singularValues()(0) / std::max(svd.singularValues()(1), 1e-300);
    s.worst_stretch = std::max(s.worst_stretch, stretch);
    stretch_sum += stretch * area;
  }
  s.mean_stretch = area_total > 0 ? stretch_sum / area_total : 0;
  s.fill = uv_total / (double(atlas.width) * atlas.height);
  s.mean_density_texels_per_m = area_total > 0 ? std::sqrt(uv_total / area_total) : 0;
  double dmin = 1e300, dmax = 0;
  for (int i = 0; i < atlas.num_charts; ++i) {
    if (chart_3d[i] <= 1e-12) continue;
    const double d = std::sqrt(chart_uv[i] / chart_3d[i]);
    dmin = std::min(dmin, d), dmax = std::max(dmax, d);
  }
  s.density_spread = dmax > 0 && dmin > 0 ? dmax / dmin : 0;
  return s;
}

void SetChartsFromUvConnectivity(Atlas* atlas) {
  const Eigen::MatrixX3i nbr = FaceAdjacency(atlas->F_uv);
  const std::vector<int> same(atlas->F_uv.rows(), 0);
  const std::vector<int> chart = Components(same, nbr, &atlas->num_charts);
  atlas->face_chart = Eigen::Map<const Eigen::VectorXi>(chart.data(), chart.size());
}

bool ReadObjWithUvs(const std::string& path, int width, int height, TriMesh* mesh, Atlas* atlas,
                    std::string* error) {
  ObjPolygons obj;
  if (!ReadObjFile(path, &obj, error)) return false;
  std::vector<Eigen::Vector3i> f, ft;
  for (size_t i = 0; i < obj.faces.size(); ++i) {
    const std::vector<int>& vi = obj.faces[i];
    const std::vector<int>& ti = obj.face_texcoords[i];
    if (ti.size() != vi.size() || *std::min_element(ti.begin(), ti.end()) < 0) {
      *error = path + ": face " + std::to_string(i) + " has a corner without a texture coordinate";
      return false;
    }
    for (size_t k = 1; k + 1 < vi.size(); ++k) {
      f.emplace_back(vi[0], vi[k], vi[k + 1]);
      ft.emplace_back(ti[0], ti[k], ti[k + 1]);
    }
  }
  if (f.empty()) {
    *error = path + ": no faces";
    return false;
  }
  TriMesh m;
  m.V.resize(obj.vertices.size(), 3);
  for (size_t i = 0; i < obj.vertices.size(); ++i) m.V.row(i) = obj.vertices[i].transpose();
  m.F.resize(f.size(), 3);
  Atlas a;
  a.width = width, a.height = height;
  a.uv.resize(obj.texcoords.size(), 2);
  for (size_t i = 0; i < obj.texcoords.size(); ++i)
    a.uv.row(i) << obj.texcoords[i].x() * width - 0.5, (1.0 - obj.texcoords[i].y()) * height - 0.5;
  a.F_uv.resize(f.size(), 3);
  for (size_t i = 0; i < f.size(); ++i)
    m.F.row(i) = f[i].transpose(), a.F_uv.row(i) = ft[i].transpose();
  // Charts: faces connected through edges whose UV corners coincide.
  SetChartsFromUvConnectivity(&a);
  *mesh = std::move(m);
  *atlas = std::move(a);
  return true;
}

}  // namespace mvcap
