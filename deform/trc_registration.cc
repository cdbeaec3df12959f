#include "deform/trc_registration.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <regex>
#include <stdexcept>

#include "deform/point_grid.h"

namespace mvcap {
namespace {

// Height of the anterior iliac spines above the floor over body height (ANSUR II: iliocristale
// height 0.60, trochanterion 0.52 of the stature; the spines lie between): where the pelvis
// markers' centroid starts before the closest-point fit.
constexpr double kPelvisMarkersOverHeight = 0.55;
// Scan vertices within this fraction of the height of that level give the pelvis' centre.
constexpr double kPelvisBand = 0.05;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The side of `name` for the base names in `bases` (lower case): 0 left, 1 right, -1 no match.
int SidedMatch(const std::string& name, std::initializer_list<const char*> bases) {
  const std::string n = Lower(name);
  for (const char* b : bases) {
    const std::string base = b;
    if (n.size() == base.size() + 1 && n.compare(1, std::string::npos, base) == 0 &&
        (n[0] == 'l' || n[0] == 'r'))
      return n[0] == 'l' ? 0 : 1;
    for (const std::string sep : {"", "_"}) {
      const std::string stem = base + sep;
      if (n.size() == stem.size() + 1 && n.compare(0, stem.size(), stem) == 0 &&
          (n.back() == 'l' || n.back() == 'r'))
        return n.back() == 'l' ? 0 : 1;
    }
  }
  return -1;
}

bool IsThorax(const std::string& name) {
  static const std::regex thorax("^[lr]?(c7|t[0-9]{1,2}|ster|strn|xiph|clav).*");
  return std::regex_match(Lower(name), thorax);
}

bool IsFoot(const std::string& name) {
  static const std::regex foot(".*(hee|toe|ank|mall|mt[0-9]|mth|calc).*");
  return std::regex_match(Lower(name), foot);
}

// The mean of the finite rows `idx` of P (-1 entries skipped); false with none.
bool MeanOf(const Eigen::MatrixX3d& P, std::initializer_list<int> idx, Eigen::Vector3d* mean) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i : idx)
    if (i >= 0 && P.row(i).allFinite()) sum += P.row(i).transpose(), ++n;
  if (n == 0) return false;
  *mean = sum / n;
  return true;
}

// The markers' left, front and up (TRC axes) from the pelvis, checked against the thorax.
bool TrcBodyAxes(const Eigen::MatrixX3d& P, const TrcMarkerRoles& roles, Eigen::Matrix3d* axes,
                 Eigen::Vector3d* pelvis, std::string* error) {
  Eigen::Vector3d left_sum = Eigen::Vector3d::Zero();
  int pairs = 0;
  for (const int* pair : {roles.asis, roles.psis})
    if (pair[0] >= 0 && pair[1] >= 0 && P.row(pair[0]).allFinite() && P.row(pair[1]).allFinite())
      left_sum += (P.row(pair[0]) - P.row(pair[1])).transpose(), ++pairs;
  Eigen::Vector3d anterior, posterior, thorax = Eigen::Vector3d::Zero();
  if (pairs == 0 || !MeanOf(P, {roles.asis[0], roles.asis[1]}, &anterior) ||
      !MeanOf(P, {roles.psis[0], roles.psis[1]}, &posterior)) {
    *error =
        "cannot register the markers: their names give no left and right pelvis markers "
        "(ASIS and PSIS, or Vicon's LASI/RASI/LPSI/RPSI) in the reference frame";
    return false;
  }
  int n = 0;
  for (int i : roles.thorax)
    if (P.row(i).allFinite()) thorax += P.row(i).transpose(), ++n;
  if (n == 0) {
    *error =
        "cannot register the markers: no thorax marker (C7, T1-T12, sternum, clavicle) "
        "in the reference frame to tell up from down";
    return false;
  }
  thorax /= n;
  // Up along the trunk (the anterior and posterior spines differ in height by the pelvis' tilt).
  MeanOf(P, {roles.asis[0], roles.asis[1], roles.psis[0], roles.psis[1]}, pelvis);
  const Eigen::Vector3d left = left_sum.normalized();
  Eigen::Vector3d up = thorax - *pelvis;
  up = (up - up.dot(left) * left).normalized();
  const Eigen::Vector3d front = left.cross(up);  // left = up x front
  if ((anterior - posterior).dot(front) <= 0) {
    *error =
        "cannot register the markers: the anterior pelvis markers lie behind the posterior "
        "ones for the left/right the names give (mirrored names?)";
    return false;
  }
  axes->col(0) = left;
  axes->col(1) = front;
  axes->col(2) = up;
  return true;
}

// The world's body axes: front +y, up +z, left = up x front.
Eigen::Matrix3d WorldAxes() {
  Eigen::Matrix3d w;
  w.col(1) = Eigen::Vector3d::UnitY();
  w.col(2) = Eigen::Vector3d::UnitZ();
  w.col(0) = w.col(2).cross(w.col(1));
  return w;
}

// Closest-point iterations moving the markers M (world) onto the points of `grid` (rows of
// S); returns the motion applied (world -> world) and fills the RMS figures.
Eigen::Isometry3d ClosestPointFit(const Eigen::MatrixX3d& M, const Eigen::MatrixX3d& S,
                                  const PointGrid& grid, int iterations, double* initial_rms,
                                  double* rms, int* done) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  auto residual = [&](const Eigen::Isometry3d& X, Eigen::Matrix3Xd* targets) {
    double sum = 0.0;
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      const Eigen::Vector3d q = X * Eigen::Vector3d(M.row(i).transpose());
      int nearest = -1;
      const double d = grid.Nearest(q, &nearest);
      sum += d * d;
      if (targets) targets->col(i) = S.row(nearest).transpose();
    }
    return std::sqrt(sum / static_cast<double>(M.rows()));
  };
  *initial_rms = residual(T, nullptr);
  *rms = *initial_rms;
  *done = 0;
  // First translations only (from a start a body part away, a turn lets sparse markers slide
  // around a smooth trunk), then rigid steps (the markers' up from the trunk is not the scan's
  // vertical when the performer leans).
  for (bool rigid : {false, true})
    for (int it = 0; it < iterations; ++it) {
      Eigen::Matrix3Xd targets(3, M.rows());
      residual(T, &targets);
      Eigen::Matrix3Xd moved(3, M.rows());
      for (Eigen::Index i = 0; i < M.rows(); ++i)
        moved.col(i) = T * Eigen::Vector3d(M.row(i).transpose());
      Eigen::Isometry3d next = T;
      if (rigid)
        next = Eigen::Isometry3d(Eigen::Matrix4d(Eigen::umeyama(moved, targets, false))) * T;
      else
        next.pretranslate((targets - moved).rowwise().mean());
      const double r = residual(next, nullptr);
      ++*done;
      if (r >= *rms - 1e-7) break;
      T = next;
      *rms = r;
    }
  return T;
}

}  // namespace

void TrcRegistrationOptions::Check() const {
  if (icp_iterations < 1) throw std::invalid_argument("TrcRegistrationOptions: icp_iterations < 1");
  if (!(max_surface_distance_m > 0))
    throw std::invalid_argument("TrcRegistrationOptions: max_surface_distance_m not positive");
}

TrcMarkerRoles FindTrcMarkerRoles(const std::vector<std::string>& names) {
  TrcMarkerRoles roles;
  for (size_t k = 0; k < names.size(); ++k) {
    const int i = static_cast<int>(k);
    const int a = SidedMatch(names[k], {"asis", "asi"}), p = SidedMatch(names[k], {"psis", "psi"});
    if (a >= 0 && roles.asis[a] < 0)
      roles.asis[a] = i;
    else if (p >= 0 && roles.psis[p] < 0)
      roles.psis[p] = i;
    else if (IsThorax(names[k]))
      roles.thorax.push_back(i);
    else if (IsFoot(names[k]))
      roles.feet.push_back(i);
  }
  return roles;
}

std::string TrcRegistrationSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "marker registration: %d pelvis and %d thorax markers fitted rigidly to the scan's "
                "surface, RMS %.4f -> %.4f m (%d iterations)",
                pelvis_markers, thorax_markers, initial_rms_m, fit_rms_m, iterations);
  std::string out = buf;
  if (feet_markers == 0)
    out +=
        "; no foot markers: the body's height is not checked against the markers (scale from "
        "the TRC's units) and the legs have no markers to follow";
  else
    out += "; " + std::to_string(feet_markers) + " foot markers";
  if (!off_surface.empty()) {
    out += "; " + std::to_string(off_surface.size()) + " markers off the scan's surface left out:";
    for (const std::string& n : off_surface) out += " " + n;
  }
  return out;
}

bool RegisterTrcToScan(const TrcData& data, int reference_frame, const TriMesh& scan,
                       const ScanAnatomy& anatomy, const TrcRegistrationOptions& options,
                       RegisteredTrc* out, TrcRegistrationSummary* summary, std::string* error) {
  options.Check();
  if (reference_frame < 0 || reference_frame >= data.num_frames()) {
    *error = "reference frame " + std::to_string(reference_frame) + " out of range";
    return false;
  }
  const Eigen::MatrixX3d& P = data.positions[reference_frame];
  const TrcMarkerRoles roles = FindTrcMarkerRoles(data.marker_names);
  Eigen::Matrix3d trc_axes;
  Eigen::Vector3d pelvis;
  if (!TrcBodyAxes(P, roles, &trc_axes, &pelvis, error)) return false;
  TrcRegistrationSummary s;
  s.feet_markers = static_cast<int>(roles.feet.size());
  // The scan: its anatomy onto the world axes, the floor point at the origin.
  const Eigen::Matrix3d world = WorldAxes();
  Eigen::Matrix3d scan_axes;
  scan_axes << anatomy.left, anatomy.front, anatomy.up;
  RegisteredTrc r;
  r.world_from_scan.scale = anatomy.metres_per_unit;
  r.world_from_scan.R = world * scan_axes.transpose();
  r.world_from_scan.t = -anatomy.metres_per_unit * (r.world_from_scan.R * anatomy.floor_point);
  const Eigen::MatrixX3d S = r.world_from_scan.Apply(scan.V);
  // The markers: turned onto the world axes, the pelvis markers' centroid at the scan's pelvis.
  const double height_m = anatomy.height * anatomy.metres_per_unit;
  const double z = kPelvisMarkersOverHeight * height_m;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int n = 0;
  for (Eigen::Index v = 0; v < S.rows(); ++v)
    if (std::abs(S(v, 2) - z) < kPelvisBand * height_m) centre += S.row(v).transpose(), ++n;
  centre = n > 0 ? Eigen::Vector3d(centre / n) : Eigen::Vector3d(0, 0, z);
  centre.z() = z;
  r.world_from_trc.R = world * trc_axes.transpose();
  r.world_from_trc.t = centre - r.world_from_trc.R * pelvis;
  // The closest-point fit (a translation) of the pelvis and thorax markers present.
  std::vector<int> fitted;
  for (int i : {roles.asis[0], roles.asis[1], roles.psis[0], roles.psis[1]})
    if (i >= 0 && P.row(i).allFinite()) fitted.push_back(i), ++s.pelvis_markers;
  for (int i : roles.thorax)
    if (P.row(i).allFinite()) fitted.push_back(i), ++s.thorax_markers;
  Eigen::MatrixX3d M(fitted.size(), 3);
  for (size_t k = 0; k < fitted.size(); ++k) M.row(k) = P.row(fitted[k]);
  M = r.world_from_trc.Apply(M);
  const PointGrid grid(S, 0.05);
  const Eigen::Isometry3d T = ClosestPointFit(M, S, grid, options.icp_iterations, &s.initial_rms_m,
                                              &s.fit_rms_m, &s.iterations);
  r.world_from_trc.R = T.linear() * r.world_from_trc.R;
  r.world_from_trc.t = T.linear() * r.world_from_trc.t + T.translation();
  s.fitted_markers = static_cast<int>(fitted.size());
  // Markers on the body as scanned.
  const Eigen::MatrixX3d W = r.world_from_trc.Apply(P);
  r.on_surface.assign(P.rows(), 0);
  for (Eigen::Index i = 0; i < W.rows(); ++i) {
    if (!W.row(i).allFinite()) continue;
    r.on_surface[i] = grid.Nearest(W.row(i).transpose()) <= options.max_surface_distance_m;
    if (!r.on_surface[i]) s.off_surface.push_back(data.marker_names[i]);
  }
  *out = std::move(r);
  if (summary) *summary = s;
  return true;
}

}  // namespace mvcap
