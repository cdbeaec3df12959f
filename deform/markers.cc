#include "deform/markers.h"

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <utility>

#include "core/atomic_file.h"

namespace mvcap {

bool ReadMarkers(const std::string& path, std::vector<MarkerPair>* markers, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open markers file";
    return false;
  }
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    *error = path + ": not valid JSON (" + std::string(e.what()) + ")";
    return false;
  }
  if (!j.is_object() || !j.contains("markers") || !j["markers"].is_array()) {
    *error = path + ": no \"markers\" array";
    return false;
  }
  std::vector<MarkerPair> out;
  const auto& arr = j["markers"];
  for (size_t i = 0; i < arr.size(); ++i) {
    const auto& m = arr[i];
    if (!m.is_object() || !m.contains("template") || !m.contains("scan") ||
        !m["template"].is_number_integer() || !m["scan"].is_number_integer()) {
      *error = path + ": marker " + std::to_string(i) +
               " needs integer \"template\" and \"scan\" vertex indices";
      return false;
    }
    const auto index = [&](const char* key, int* out) {
      const nlohmann::json& v = m[key];
      if (v.is_number_unsigned() ? v.get<uint64_t>() > uint64_t{INT32_MAX}
                                 : (v.get<int64_t>() < 0 || v.get<int64_t>() > INT32_MAX)) {
        *error = path + ": marker " + std::to_string(i) + ": \"" + key + "\" " + v.dump() +
                 " is not a vertex index (0.." + std::to_string(INT32_MAX) + ")";
        return false;
      }
      *out = static_cast<int>(v.get<int64_t>());
      return true;
    };
    MarkerPair p;
    if (!index("template", &p.template_vertex) || !index("scan", &p.scan_vertex)) return false;
    if (m.contains("weight")) {
      if (!m["weight"].is_number() || !std::isfinite(m["weight"].get<double>()) ||
          !(m["weight"].get<double>() > 0)) {
        *error = path + ": marker " + std::to_string(i) + " needs a finite \"weight\" > 0";
        return false;
      }
      p.weight = m["weight"].get<double>();
    }
    out.push_back(p);
  }
  *markers = std::move(out);
  return true;
}

bool WriteMarkers(const std::string& path, const std::vector<MarkerPair>& markers,
                  std::string* error) {
  nlohmann::json arr = nlohmann::json::array();
  for (const MarkerPair& m : markers)
    arr.push_back({{"template", m.template_vertex}, {"scan", m.scan_vertex}, {"weight", m.weight}});
  return WriteFileAtomic(path, nlohmann::json{{"markers", arr}}.dump(1) + "\n", error);
}

bool ValidateMarkers(const std::vector<MarkerPair>& markers, int num_template_points,
                     int num_scan_vertices, std::string* error) {
  if (markers.size() < 4) {
    *error = "need at least 4 markers, got " + std::to_string(markers.size());
    return false;
  }
  std::set<int> seen_t, seen_s;
  for (size_t i = 0; i < markers.size(); ++i) {
    const MarkerPair& m = markers[i];
    const std::string who = "marker " + std::to_string(i);
    if (m.template_vertex < 0 || m.template_vertex >= num_template_points) {
      *error = who + ": template vertex " + std::to_string(m.template_vertex) +
               " does not exist (template has " + std::to_string(num_template_points) + ")";
      return false;
    }
    if (m.scan_vertex < 0 || m.scan_vertex >= num_scan_vertices) {
      *error = who + ": scan vertex " + std::to_string(m.scan_vertex) +
               " does not exist (scan has " + std::to_string(num_scan_vertices) + ")";
      return false;
    }
    if (!seen_t.insert(m.template_vertex).second) {
      *error = who + ": duplicate template vertex " + std::to_string(m.template_vertex);
      return false;
    }
    if (!seen_s.insert(m.scan_vertex).second) {
      *error = who + ": duplicate scan vertex " + std::to_string(m.scan_vertex);
      return false;
    }
    if (!(m.weight > 0) || !std::isfinite(m.weight)) {
      *error = who + ": weight must be finite and > 0";
      return false;
    }
  }
  return true;
}

std::vector<int> ProposeScanPartners(const Eigen::MatrixX3d& template_points,
                                     const Eigen::MatrixX3d& scan_V) {
  if (scan_V.rows() < template_points.rows())
    throw std::invalid_argument("ProposeScanPartners: fewer scan vertices than template points");
  std::vector<int> out;
  std::set<int> taken;
  for (Eigen::Index k = 0; k < template_points.rows(); ++k) {
    const Eigen::VectorXd d2 = (scan_V.rowwise() - template_points.row(k)).rowwise().squaredNorm();
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < scan_V.rows(); ++v)
      if (d2[v] < best_d && !taken.count(static_cast<int>(v))) {
        best_d = d2[v];
        best = static_cast<int>(v);
      }
    taken.insert(best);
    out.push_back(best);
  }
  return out;
}

std::vector<int> ProposeScanPartnersBySegment(const Eigen::MatrixX3d& template_points,
                                              const std::vector<int>& template_labels,
                                              const Eigen::MatrixX3d& scan_V,
                                              const std::vector<int>& scan_labels,
                                              const std::vector<int>& parents) {
  if (static_cast<Eigen::Index>(template_labels.size()) != template_points.rows() ||
      static_cast<Eigen::Index>(scan_labels.size()) != scan_V.rows())
    throw std::invalid_argument("ProposeScanPartnersBySegment: one label per point and vertex");
  if (scan_V.rows() < template_points.rows())
    throw std::invalid_argument("ProposeScanPartnersBySegment: fewer scan vertices than points");
  auto parent = [&](int l) {
    return l >= 0 && l < static_cast<int>(parents.size()) ? parents[l] : -1;
  };
  std::vector<int> out;
  std::set<int> taken;
  for (Eigen::Index k = 0; k < template_points.rows(); ++k) {
    const int lk = template_labels[k];
    const Eigen::VectorXd d2 = (scan_V.rowwise() - template_points.row(k)).rowwise().squaredNorm();
    int best = -1, any = -1;
    double best_d = std::numeric_limits<double>::infinity(), any_d = best_d;
    for (Eigen::Index v = 0; v < scan_V.rows(); ++v) {
      if (taken.count(static_cast<int>(v))) continue;
      if (d2[v] < any_d) any_d = d2[v], any = static_cast<int>(v);
      const int lv = scan_labels[v];
      const bool compatible = lv == lk || parent(lv) == lk || parent(lk) == lv;
      if (compatible && d2[v] < best_d) best_d = d2[v], best = static_cast<int>(v);
    }
    if (best < 0) best = any;
    taken.insert(best);
    out.push_back(best);
  }
  return out;
}

std::vector<int> ProposeScanPartnersAlongRays(const Eigen::MatrixX3d& template_points,
                                              const Eigen::MatrixX3d& origins,
                                              const std::vector<int>& template_labels,
                                              const Eigen::MatrixX3d& scan_V,
                                              const std::vector<int>& scan_labels,
                                              const std::vector<int>& parents, double cone_slope,
                                              double cone_width_m) {
  if (origins.rows() != template_points.rows())
    throw std::invalid_argument("ProposeScanPartnersAlongRays: one origin per point");
  // The closest compatible vertices first (also checks the other sizes), then the rays.
  std::vector<int> out =
      ProposeScanPartnersBySegment(template_points, template_labels, scan_V, scan_labels, parents);
  auto parent = [&](int l) {
    return l >= 0 && l < static_cast<int>(parents.size()) ? parents[l] : -1;
  };
  std::set<int> taken;
  for (Eigen::Index k = 0; k < template_points.rows(); ++k) {
    const int lk = template_labels[k];
    const Eigen::Vector3d o = origins.row(k).transpose();
    const Eigen::Vector3d ray = template_points.row(k).transpose() - o;
    // The compatible untaken vertices in the cone; where the ray first meets them (the skin
    // it leaves by), and there the vertex nearest the ray.
    std::vector<std::pair<double, double>> t_perp;  // along the ray, from the ray
    std::vector<int> in_cone;
    double first_t = std::numeric_limits<double>::infinity();
    if (ray.norm() > 0) {
      const Eigen::Vector3d dir = ray.normalized();
      for (Eigen::Index v = 0; v < scan_V.rows(); ++v) {
        const int lv = scan_labels[v];
        if (!(lv == lk || parent(lv) == lk || parent(lk) == lv) || taken.count(static_cast<int>(v)))
          continue;
        const Eigen::Vector3d x = scan_V.row(v).transpose() - o;
        const double t = x.dot(dir), perp = (x - t * dir).norm();
        if (t <= 0 || perp > cone_slope * t + cone_width_m) continue;
        in_cone.push_back(static_cast<int>(v));
        t_perp.emplace_back(t, perp);
        first_t = std::min(first_t, t);
      }
    }
    int best = -1;
    double best_perp = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < in_cone.size(); ++i)
      if (t_perp[i].first <= first_t + cone_width_m && t_perp[i].second < best_perp)
        best_perp = t_perp[i].second, best = in_cone[i];
    if (best >= 0) out[k] = best;
    if (taken.count(out[k])) {  // the closest-point choice was taken by an earlier ray
      best = -1;
      double best_d = std::numeric_limits<double>::infinity();
      for (Eigen::Index v = 0; v < scan_V.rows(); ++v) {
        if (taken.count(static_cast<int>(v))) continue;
        const double d = (scan_V.row(v) - template_points.row(k)).squaredNorm();
        if (d < best_d) best_d = d, best = static_cast<int>(v);
      }
      out[k] = best;
    }
    taken.insert(out[k]);
  }
  return out;
}

namespace {

// The farthest-point subset of `vertices` (rows of V) of `count` entries, started from the
// first, in the order picked.
std::vector<int> FarthestPointSubset(const Eigen::MatrixX3d& V, const std::vector<int>& vertices,
                                     int count) {
  std::vector<int> kept = {vertices[0]};
  std::vector<double> dist(vertices.size(), std::numeric_limits<double>::infinity());
  while (static_cast<int>(kept.size()) < count) {
    const Eigen::RowVector3d last = V.row(kept.back());
    size_t best = 0;
    for (size_t i = 0; i < vertices.size(); ++i) {
      dist[i] = std::min(dist[i], (V.row(vertices[i]) - last).squaredNorm());
      if (dist[i] > dist[best]) best = i;
    }
    kept.push_back(vertices[best]);
  }
  return kept;
}

}  // namespace

void DefaultMarkerOptions::Check() const {
  if (!(front.norm() > 0)) throw std::invalid_argument("DefaultMarkerOptions: front is zero");
  if (!(ring_tolerance_m > 0))
    throw std::invalid_argument("DefaultMarkerOptions: ring_tolerance_m must be > 0");
  if (max_markers < 4)
    throw std::invalid_argument("DefaultMarkerOptions: max_markers must be >= 4");
  if (!(min_ring_bone_m > 0))
    throw std::invalid_argument("DefaultMarkerOptions: min_ring_bone_m must be > 0");
}

std::vector<int> DefaultTemplateMarkers(const Eigen::MatrixX3d& V, const std::vector<int>& labels,
                                        const Eigen::MatrixX3d& joints,
                                        const std::vector<int>& parents,
                                        const DefaultMarkerOptions& options) {
  options.Check();
  const int J = static_cast<int>(joints.rows());
  if (static_cast<int>(parents.size()) != J)
    throw std::invalid_argument("DefaultTemplateMarkers: parents must have #J entries");
  if (!labels.empty() && static_cast<Eigen::Index>(labels.size()) != V.rows())
    throw std::invalid_argument("DefaultTemplateMarkers: labels must have #V entries or none");
  if (!options.unmarked_joints.empty() && static_cast<int>(options.unmarked_joints.size()) != J)
    throw std::invalid_argument("DefaultTemplateMarkers: unmarked_joints must have #J entries");
  const Eigen::Vector3d front = options.front.normalized();
  std::vector<int> children(J, 0);
  for (int j = 0; j < J; ++j)
    if (parents[j] >= 0) ++children[parents[j]];
  std::vector<int> out;
  std::set<int> used;
  auto unmarked = [&](int v) {
    return !labels.empty() && !options.unmarked_joints.empty() &&
           options.unmarked_joints[labels[v]];
  };
  auto add = [&](int v) {
    if (v >= 0 && !unmarked(v) && used.insert(v).second) out.push_back(v);
  };
  // Ring of vertices closest to point c among those allowed (by segment label).
  auto ring = [&](const Eigen::Vector3d& c, int j) {
    std::vector<int> allowed;
    bool left_out = false;  // a vertex of the segment is unmarked
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      if (!labels.empty()) {
        const int l = labels[v];
        if (l != j && (parents[j] < 0 || l != parents[j])) continue;
      }
      if (unmarked(static_cast<int>(v))) {
        left_out = true;
        continue;
      }
      allowed.push_back(static_cast<int>(v));
    }
    if (allowed.empty() && left_out) return allowed;
    if (allowed.empty())
      for (Eigen::Index v = 0; v < V.rows(); ++v) allowed.push_back(static_cast<int>(v));
    double dmin = std::numeric_limits<double>::infinity();
    for (int v : allowed) dmin = std::min(dmin, (V.row(v).transpose() - c).norm());
    std::vector<int> r;
    for (int v : allowed)
      if ((V.row(v).transpose() - c).norm() <= dmin + options.ring_tolerance_m) r.push_back(v);
    return r;
  };
  auto extreme = [&](const std::vector<int>& r, const Eigen::Vector3d& dir) {
    int best = -1;
    double best_s = -std::numeric_limits<double>::infinity();
    for (int v : r) {
      const double s = V.row(v).dot(dir);
      if (s > best_s) {
        best_s = s;
        best = v;
      }
    }
    return best;
  };
  // Bones (named by their end joint) long enough for a ring at mid-bone, and the joints at
  // either end of one.
  std::vector<char> ring_bone(J, 0), on_ring_bone(J, 0);
  if (options.mid_bone_rings)
    for (int j = 0; j < J; ++j) {
      const int p = parents[j];
      if (p < 0 || (joints.row(j) - joints.row(p)).norm() < options.min_ring_bone_m) continue;
      ring_bone[j] = on_ring_bone[j] = on_ring_bone[p] = 1;
    }
  for (int j = 0; j < J; ++j) {
    if (on_ring_bone[j]) continue;
    const Eigen::Vector3d c = joints.row(j).transpose();
    const std::vector<int> r = ring(c, j);
    add(extreme(r, front));
    add(extreme(r, -front));
    // Torso joints: the root and joints with more than one child, or on the path between them.
    const bool torso = parents[j] < 0 || children[j] > 1 ||
                       (children[j] == 1 && parents[j] >= 0 && parents[parents[j]] < 0);
    if (torso) {
      const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d side = up.cross(front).normalized();
      add(extreme(r, side));
      add(extreme(r, -side));
    }
  }
  for (int j = 0; j < J; ++j) {
    if (!ring_bone[j]) continue;
    const Eigen::Vector3d a = joints.row(parents[j]).transpose(), b = joints.row(j).transpose();
    const Eigen::Vector3d axis = (b - a).normalized();
    // Front perpendicular to the bone (up for a bone along the front, such as a foot).
    Eigen::Vector3d ahead = front - front.dot(axis) * axis;
    if (ahead.norm() < 0.3) ahead = Eigen::Vector3d::UnitZ() - axis.z() * axis;
    ahead.normalize();
    const Eigen::Vector3d side = axis.cross(ahead);
    const std::vector<int> r = ring(0.5 * (a + b), parents[j]);
    for (const Eigen::Vector3d& dir :
         {ahead, Eigen::Vector3d(-ahead), side, Eigen::Vector3d(-side)})
      add(extreme(r, dir));
  }
  if (options.mid_bone_markers && !options.mid_bone_rings) {
    for (int j = 0; j < J; ++j) {
      const int p = parents[j];
      if (p < 0 || children[p] != 1 || parents[p] < 0) continue;
      const Eigen::Vector3d a = joints.row(p).transpose(), b = joints.row(j).transpose();
      if ((b - a).norm() < 0.1) continue;  // short bones (feet, neck) have their joint markers
      const Eigen::Vector3d mid = 0.5 * (a + b);
      const std::vector<int> r = ring(mid, p);
      // Lateral: away from the body's vertical axis through the root.
      Eigen::Vector3d lateral = mid - joints.row(0).transpose();
      lateral.z() = 0;
      if (lateral.norm() < 1e-6) lateral = front;
      add(extreme(r, lateral.normalized()));
    }
  }
  if (static_cast<int>(out.size()) > options.max_markers)
    out = FarthestPointSubset(V, out, options.max_markers);
  return out;
}

}  // namespace mvcap
