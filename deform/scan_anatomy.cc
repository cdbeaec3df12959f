#include "deform/scan_anatomy.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "deform/point_grid.h"

namespace mvcap {
namespace {

constexpr double kTypicalHeightM = 1.7;
// Fractions of the height: the end slabs scored for feet/head, the sole layer, the feet and
// shin slabs for the front.
constexpr double kEndSlab = 0.12, kSoleLayer = 0.03, kFootSlab = 0.05;
constexpr double kShinLow = 0.10, kShinHigh = 0.20;

struct Unit {
  const char* name;
  double metres;
};
constexpr Unit kUnits[] = {{"m", 1.0}, {"dm", 0.1}, {"cm", 0.01}, {"mm", 0.001}, {"in", 0.0254}};

Eigen::MatrixX3d SampleSurface(const TriMesh& mesh, int count, unsigned seed) {
  std::vector<double> cumulative;
  double total = 0.0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixX3d S(count, 3);
  for (int i = 0; i < count; ++i) {
    const double pick = u(rng) * total;
    const Eigen::Index f = std::min<Eigen::Index>(
        std::lower_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(),
        mesh.F.rows() - 1);
    const double r1 = std::sqrt(u(rng)), r2 = u(rng);
    S.row(i) = (1 - r1) * mesh.V.row(mesh.F(f, 0)) + r1 * (1 - r2) * mesh.V.row(mesh.F(f, 1)) +
               r1 * r2 * mesh.V.row(mesh.F(f, 2));
  }
  return S;
}

// The centred samples, a grid on them and a subsample for mirror costs.
struct Cloud {
  Eigen::MatrixX3d P;  // centred at the area centroid
  Eigen::Vector3d centroid;
  double extent = 0.0;  // largest bounding-box edge
};

double MirrorCost(const Cloud& cloud, const PointGrid& grid, const Eigen::Vector3d& normal) {
  double sum = 0.0;
  int n = 0;
  for (Eigen::Index i = 0; i < cloud.P.rows(); i += 5, ++n) {
    const Eigen::Vector3d x = cloud.P.row(i).transpose();
    const double d = grid.Nearest(x - 2.0 * x.dot(normal) * normal);
    sum += d * d;
  }
  return std::sqrt(sum / n);
}

// The most mirror-symmetric plane normal among directions perpendicular to `axis`; *contrast
// is the mirror cost about the perpendicular in-plane direction over the best one.
Eigen::Vector3d SymmetryNormal(const Cloud& cloud, const PointGrid& grid,
                               const Eigen::Vector3d& axis, double* contrast) {
  const Eigen::Vector3d a = axis.unitOrthogonal(), b = axis.cross(a).normalized();
  auto dir = [&](double deg) {
    const double t = deg * M_PI / 180.0;
    return Eigen::Vector3d(std::cos(t) * a + std::sin(t) * b);
  };
  double best_deg = 0.0, best = std::numeric_limits<double>::infinity();
  for (double deg = 0.0; deg < 180.0; deg += 3.0) {
    const double c = MirrorCost(cloud, grid, dir(deg));
    if (c < best) best = c, best_deg = deg;
  }
  for (double step : {1.0, 0.25}) {
    const double centre = best_deg;
    for (double deg = centre - 3 * step; deg <= centre + 3 * step; deg += step) {
      const double c = MirrorCost(cloud, grid, dir(deg));
      if (c < best) best = c, best_deg = deg;
    }
  }
  *contrast = MirrorCost(cloud, grid, dir(best_deg + 90.0)) / std::max(best, 1e-300);
  return dir(best_deg);
}

std::vector<double> Project(const Eigen::MatrixX3d& P, const Eigen::Vector3d& axis) {
  const Eigen::VectorXd t = P * axis;
  return std::vector<double>(t.data(), t.data() + t.size());
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// Log of the feet-end score of the low end of `axis` over the high end: lateral spread (legs
// apart, a head is narrow) times the sample share in the end layer (flat soles, a round crown).
double FeetLowLogScore(const Cloud& cloud, const Eigen::Vector3d& axis,
                       const Eigen::Vector3d& lateral) {
  const std::vector<double> t = Project(cloud.P, axis);
  const double lo = *std::min_element(t.begin(), t.end()),
               hi = *std::max_element(t.begin(), t.end());
  const double L = hi - lo;
  double spread[2] = {0, 0}, layer[2] = {0, 0};
  int count[2] = {0, 0};
  for (Eigen::Index i = 0; i < cloud.P.rows(); ++i) {
    const double from_end[2] = {t[i] - lo, hi - t[i]};
    for (int e = 0; e < 2; ++e) {
      if (from_end[e] <= kEndSlab * L) {
        spread[e] += std::abs(cloud.P.row(i).dot(lateral));
        ++count[e];
      }
      if (from_end[e] <= kSoleLayer * L) layer[e] += 1.0;
    }
  }
  for (int e = 0; e < 2; ++e) {
    spread[e] = count[e] > 0 ? spread[e] / count[e] : 0.0;
    layer[e] = std::max(layer[e], 1.0);
  }
  return std::log(std::max(spread[0], 1e-300) / std::max(spread[1], 1e-300)) +
         std::log(layer[0] / layer[1]);
}

// Toes ahead of the shins minus heels behind, over their sum, along `front` (up given).
double FrontAsymmetry(const Cloud& cloud, const Eigen::Vector3d& up, const Eigen::Vector3d& front) {
  const std::vector<double> h = Project(cloud.P, up);
  const double lo = *std::min_element(h.begin(), h.end()),
               hi = *std::max_element(h.begin(), h.end());
  const double H = hi - lo;
  std::vector<double> feet;
  double shin = 0.0;
  int shin_count = 0;
  for (Eigen::Index i = 0; i < cloud.P.rows(); ++i) {
    const double z = (h[i] - lo) / H, d = cloud.P.row(i).dot(front);
    if (z <= kFootSlab) feet.push_back(d);
    if (z >= kShinLow && z <= kShinHigh) shin += d, ++shin_count;
  }
  if (feet.size() < 10 || shin_count < 10) return 0.0;
  shin /= shin_count;
  const double ahead = Quantile(feet, 0.98) - shin, behind = shin - Quantile(feet, 0.02);
  return (ahead - behind) / std::max(ahead + behind, 1e-300);
}

struct Axes {
  Eigen::Vector3d up, front, left;
  double symmetry_contrast = 0, up_contrast = 0, front_asymmetry = 0;
};

// Everything from the anatomy, or with `up` fixed (then up_contrast scores it as given).
Axes Detect(const Cloud& cloud, const PointGrid& grid, const Eigen::Vector3d& thinnest,
            const Eigen::Vector3d* fixed_up, const Eigen::Vector3d* fixed_front) {
  Axes a;
  if (fixed_up) {
    a.left = SymmetryNormal(cloud, grid, *fixed_up, &a.symmetry_contrast);
    a.up = *fixed_up;
    const double s = FeetLowLogScore(cloud, a.up, a.left);
    a.up_contrast = std::exp(s);  // < 1 when the given up points to the feet
  } else {
    a.left = SymmetryNormal(cloud, grid, thinnest, &a.symmetry_contrast);
    Eigen::Vector3d axis = thinnest.cross(a.left).normalized();
    const double s = FeetLowLogScore(cloud, axis, a.left);
    if (s < 0) axis = -axis;
    a.up = axis;
    a.up_contrast = std::exp(std::abs(s));
  }
  a.left = (a.left - a.left.dot(a.up) * a.up).normalized();
  Eigen::Vector3d front = a.left.cross(a.up);
  if (fixed_front) {
    a.front_asymmetry = FrontAsymmetry(cloud, a.up, front);
    if (front.dot(*fixed_front) < 0) front = -front, a.front_asymmetry = -a.front_asymmetry;
  } else {
    const double asym = FrontAsymmetry(cloud, a.up, front);
    if (asym < 0) front = -front;
    a.front_asymmetry = std::abs(asym);
  }
  a.front = front;
  a.left = a.up.cross(a.front);
  return a;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

void ChooseUnits(double height, const std::string& forced, ScanAnatomy* out) {
  char buf[160];
  if (!forced.empty()) {
    for (const Unit& u : kUnits)
      if (forced == u.name) out->metres_per_unit = u.metres;
    out->units = forced;
    std::snprintf(buf, sizeof(buf), "as given (height %.3f m)", height * out->metres_per_unit);
    out->units_reason = buf;
    return;
  }
  double best = std::numeric_limits<double>::infinity(), second = best;
  const Unit* pick = &kUnits[0];
  const Unit* next = &kUnits[0];
  for (const Unit& u : kUnits) {
    const double miss = std::abs(std::log(height * u.metres / kTypicalHeightM));
    if (miss < best) {
      second = best, next = pick;
      best = miss, pick = &u;
    } else if (miss < second) {
      second = miss, next = &u;
    }
  }
  out->metres_per_unit = pick->metres;
  out->units = pick->name;
  std::snprintf(buf, sizeof(buf),
                "the height %.4g units is %.2f m in %s (%s would give %.2f m); a person is "
                "about %.1f m",
                height, height * pick->metres, pick->name, next->name, height * next->metres,
                kTypicalHeightM);
  out->units_reason = buf;
}

}  // namespace

void ScanAnatomyOptions::Check() const {
  if (samples < 100) throw std::invalid_argument("ScanAnatomyOptions: samples < 100");
  if (!(min_symmetry_contrast > 0) || !(min_up_contrast > 0) || !(min_front_asymmetry > 0) ||
      !(max_given_axis_error_deg > 0))
    throw std::invalid_argument("ScanAnatomyOptions: thresholds must be > 0");
  bool known = units.empty();
  for (const Unit& u : kUnits) known = known || units == u.name;
  if (!known) throw std::invalid_argument("ScanAnatomyOptions: unknown unit '" + units + "'");
}

std::string ScanAnatomy::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "scan anatomy: up %s (%s, feet/head contrast %.2f), front %s (%s, toes ahead "
                "of shins by asymmetry %.2f), left %s (mirror contrast %.2f); units %s: %s",
                AxisName(up).c_str(), up_given ? "given" : "anatomy", up_contrast,
                AxisName(front).c_str(), front_given ? "given" : "anatomy", front_asymmetry,
                AxisName(left).c_str(), symmetry_contrast, units.c_str(), units_reason.c_str());
  return buf;
}

bool ParseAxis(const std::string& text, Eigen::Vector3d* axis, std::string* error) {
  std::string s;
  for (char c : text) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  double sign = 1.0;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    sign = s[0] == '-' ? -1.0 : 1.0;
    s = s.substr(1);
  }
  if (s.size() != 1 || s[0] < 'x' || s[0] > 'z') {
    *error = "axis '" + text + "': expected +x, -x, +y, -y, +z or -z";
    return false;
  }
  *axis = sign * Eigen::Vector3d::Unit(s[0] - 'x');
  return true;
}

std::string AxisName(const Eigen::Vector3d& v) {
  for (int k = 0; k < 3; ++k)
    if (std::abs(std::abs(v[k]) - 1.0) < 1e-6)
      return std::string(v[k] > 0 ? "+" : "-") + char('x' + k);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "(%.2f, %.2f, %.2f)", v.x(), v.y(), v.z());
  return buf;
}

bool FindScanAnatomy(const TriMesh& scan, const ScanAnatomyOptions& options, ScanAnatomy* out,
                     std::string* error) {
  options.Check();
  if (scan.F.rows() < 4) {
    *error = "scan anatomy needs a surface (at least 4 triangles)";
    return false;
  }
  Cloud cloud;
  const Eigen::MatrixX3d S = SampleSurface(scan, options.samples, options.seed);
  cloud.centroid = S.colwise().mean().transpose();
  cloud.P = S.rowwise() - cloud.centroid.transpose();
  cloud.extent = (S.colwise().maxCoeff() - S.colwise().minCoeff()).maxCoeff();
  const PointGrid grid(cloud.P, cloud.extent / 40.0);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cloud.P.transpose() * cloud.P /
                                                    double(S.rows()));
  const Eigen::Vector3d thinnest = es.eigenvectors().col(0);
  const Axes free_axes = Detect(cloud, grid, thinnest, nullptr, nullptr);
  const bool up_sure = free_axes.symmetry_contrast >= options.min_symmetry_contrast &&
                       free_axes.up_contrast >= options.min_up_contrast;
  const bool front_sure = up_sure && free_axes.front_asymmetry >= options.min_front_asymmetry;
  const bool has_up = options.given_up.norm() > 0, has_front = options.given_front.norm() > 0;
  char buf[512];
  if (has_up && up_sure &&
      AngleDeg(options.given_up, free_axes.up) > options.max_given_axis_error_deg) {
    std::snprintf(buf, sizeof(buf),
                  "--scan-up %s contradicts the scan's anatomy: its feet-to-head axis is %s "
                  "(feet/head contrast %.2f, mirror contrast %.2f)",
                  AxisName(options.given_up.normalized()).c_str(), AxisName(free_axes.up).c_str(),
                  free_axes.up_contrast, free_axes.symmetry_contrast);
    *error = buf;
    return false;
  }
  if (has_front && front_sure &&
      AngleDeg(options.given_front, free_axes.front) > options.max_given_axis_error_deg) {
    std::snprintf(buf, sizeof(buf),
                  "--scan-front %s contradicts the scan's anatomy: its toes point along %s "
                  "(asymmetry %.2f)",
                  AxisName(options.given_front.normalized()).c_str(),
                  AxisName(free_axes.front).c_str(), free_axes.front_asymmetry);
    *error = buf;
    return false;
  }
  Axes axes = free_axes;
  if (has_up || has_front) {
    Eigen::Vector3d up = has_up ? options.given_up.normalized() : free_axes.up;
    if (has_front && !has_up && !up_sure) {
      *error = "the scan's up axis is ambiguous from its anatomy (feet/head contrast " +
               std::to_string(free_axes.up_contrast) + "); give --scan-up as well";
      return false;
    }
    if (has_front && std::abs(options.given_front.normalized().dot(up)) > 0.5) {
      *error = "--scan-front " + AxisName(options.given_front.normalized()) +
               " is not perpendicular to the up axis " + AxisName(up);
      return false;
    }
    const Eigen::Vector3d front_hint = options.given_front.normalized();
    axes = Detect(cloud, grid, thinnest, &up, has_front ? &front_hint : nullptr);
    if (has_front) {
      axes.front = (front_hint - front_hint.dot(up) * up).normalized();
      axes.left = up.cross(axes.front);
    }
    if (has_up && axes.up_contrast < 1.0 / options.min_up_contrast) {
      std::snprintf(buf, sizeof(buf),
                    "--scan-up %s contradicts the scan's anatomy: it points to the feet "
                    "(feet/head contrast %.2f)",
                    AxisName(up).c_str(), 1.0 / axes.up_contrast);
      *error = buf;
      return false;
    }
    if (has_up) axes.up_contrast = std::max(axes.up_contrast, 1.0 / axes.up_contrast);
  } else if (!up_sure) {
    std::snprintf(buf, sizeof(buf),
                  "cannot tell the scan's up axis from its anatomy (feet/head contrast %.2f, "
                  "need %.2f; mirror contrast %.2f, need %.2f); give --scan-up (e.g. --scan-up "
                  "+y)",
                  free_axes.up_contrast, options.min_up_contrast, free_axes.symmetry_contrast,
                  options.min_symmetry_contrast);
    *error = buf;
    return false;
  }
  if (!has_front && axes.front_asymmetry < options.min_front_asymmetry) {
    std::snprintf(buf, sizeof(buf),
                  "cannot tell the scan's front from its anatomy (toes-ahead asymmetry %.2f, "
                  "need %.2f); give --scan-front (e.g. --scan-front +z)",
                  axes.front_asymmetry, options.min_front_asymmetry);
    *error = buf;
    return false;
  }
  out->up = axes.up;
  out->front = axes.front;
  out->left = axes.up.cross(axes.front);
  out->symmetry_contrast = axes.symmetry_contrast;
  out->up_contrast = axes.up_contrast;
  out->front_asymmetry = axes.front_asymmetry;
  out->up_given = has_up;
  out->front_given = has_front;
  const Eigen::VectorXd h = scan.V * out->up;
  out->height = h.maxCoeff() - h.minCoeff();
  out->floor_point = cloud.centroid + (h.minCoeff() - cloud.centroid.dot(out->up)) * out->up;
  ChooseUnits(out->height, options.units, out);
  return true;
}

}  // namespace mvcap
