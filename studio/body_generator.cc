// OpenMesh's PropertyT<Vec3d>::push_back copies a default (uninitialized by design) vector
// (GCC's warning; clang has no -Wmaybe-uninitialized).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include "studio/body_generator.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <unordered_map>
#include <utility>
#include <vector>

namespace mvcap {
namespace {

using Eigen::Vector3d;
// Process CPU time: the generator is single-threaded, so this is its cost on one core even
// when the machine is shared.
struct Clock {
  using time_point = std::clock_t;
  static time_point now() { return std::clock(); }
};

double Seconds(std::clock_t a, std::clock_t b) {
  return static_cast<double>(b - a) / CLOCKS_PER_SEC;
}

constexpr double kPi = 3.14159265358979323846;

// splitmix64: portable, so the bumps are the same on every standard library.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Normal() {  // Box-Muller
    const double u1 = 1.0 - Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  uint64_t state_;
};

double Sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

// Polynomial smooth minimum (Quilez): equals min(a, b) when |a - b| >= k.
double SmoothMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

// One blob of the body, riding with `joint` (its segment).
struct Primitive {
  int joint = 0;
  bool cone = true;
  // Round cone from a (radius ra) to b (radius rb), exact signed distance.
  Vector3d a, b;
  double ra = 0, rb = 0;
  Vector3d ba;
  double l2 = 0, rr = 0, a2 = 0, il2 = 0;
  // Ellipsoid: centre c, axes the rows of local_from_world, radii r (Quilez's bound).
  Vector3d c;
  Eigen::Matrix3d local_from_world = Eigen::Matrix3d::Identity();
  Vector3d r;
  double blend = 0;  // smooth-union radius with what precedes it, m
  // Bounding sphere, for skipping far primitives.
  Vector3d bound_c;
  double bound_r = 0;

  double Eval(const Vector3d& p) const {
    if (cone) {
      const Vector3d pa = p - a;
      const double y = pa.dot(ba);
      const double z = y - l2;
      const double x2 = (pa * l2 - ba * y).squaredNorm();
      const double y2 = y * y * l2;
      const double z2 = z * z * l2;
      const double k = Sign(rr) * rr * rr * x2;
      if (Sign(z) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
      if (Sign(y) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
      return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
    }
    const Vector3d q = local_from_world * (p - c);
    const double k0 = q.cwiseQuotient(r).norm();
    const double k1 = q.cwiseQuotient(r.cwiseProduct(r)).norm();
    if (k1 < 1e-12) return -r.minCoeff();
    return k0 * (k0 - 1.0) / k1;
  }
};

Primitive Cone(int joint, const Vector3d& a, const Vector3d& b, double ra, double rb) {
  Primitive p;
  p.joint = joint;
  p.cone = true;
  p.a = a;
  p.b = b;
  p.ra = ra;
  p.rb = rb;
  p.ba = b - a;
  p.l2 = p.ba.squaredNorm();
  p.rr = ra - rb;
  p.a2 = p.l2 - p.rr * p.rr;
  if (!(p.a2 > 0.0)) throw std::logic_error("body: round cone shorter than its radius change");
  p.il2 = 1.0 / p.l2;
  p.bound_c = 0.5 * (a + b);
  p.bound_r = 0.5 * std::sqrt(p.l2) + std::max(ra, rb);
  return p;
}

Primitive Ellipsoid(int joint, const Vector3d& c, const Eigen::Matrix3d& world_from_local,
                    const Vector3d& radii) {
  Primitive p;
  p.joint = joint;
  p.cone = false;
  p.c = c;
  p.local_from_world = world_from_local.transpose();
  p.r = radii;
  p.bound_c = c;
  p.bound_r = radii.maxCoeff();
  return p;
}

struct Wave {
  Vector3d k;  // wave vector, rad/m
  double phase = 0, amplitude = 0;
};

// The body model: rest joints, primitives, blend radius, bumps.
struct BodyModel {
  Eigen::MatrixX3d joints;  // 19 x 3
  std::vector<Primitive> prims;
  double blend_k = 0;  // the largest primitive blend radius
  double bound_margin = 0;
  std::vector<Wave> waves;
  double detail_amplitude = 0;

  double Base(const Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Primitive& q : prims) {
      const double lower = (p - q.bound_c).norm() - q.bound_r - bound_margin;
      if (lower > best + q.blend) continue;  // cannot change the smooth minimum
      best = SmoothMin(best, q.Eval(p), q.blend);
    }
    return best;
  }
  double Detail(const Vector3d& p) const {
    double d = 0.0;
    for (const Wave& w : waves) d += w.amplitude * std::sin(w.k.dot(p) + w.phase);
    return d;
  }
  double Field(const Vector3d& p) const {
    const double base = Base(p);
    if (waves.empty() || std::abs(base) > 10.0 * detail_amplitude + blend_k) return base;
    return base + Detail(p);
  }
  // Forward differences from a known value f = Field(p).
  Vector3d GradientFrom(const Vector3d& p, double f, double eps) const {
    Vector3d g;
    for (int k = 0; k < 3; ++k) {
      Vector3d a = p;
      a[k] += eps;
      g[k] = (Field(a) - f) / eps;
    }
    return g;
  }
  Vector3d Gradient(const Vector3d& p, double eps) const {
    Vector3d g;
    for (int k = 0; k < 3; ++k) {
      Vector3d a = p, b = p;
      a[k] += eps;
      b[k] -= eps;
      g[k] = (Field(a) - Field(b)) / (2.0 * eps);
    }
    return g;
  }
  // Segment distances (without bumps): min over the segment's primitives, +inf if none.
  void SegmentDistances(const Vector3d& p, std::array<double, kNumStandardJoints>* d) const {
    d->fill(std::numeric_limits<double>::infinity());
    for (const Primitive& q : prims) (*d)[q.joint] = std::min((*d)[q.joint], q.Eval(p));
  }
};

using J = StandardJoint;
int Idx(J j) { return static_cast<int>(j); }

BodyModel BuildModel(const BodyParams& bp) {
  const double lh = bp.leg_length_scale;
  const double du = 0.91 * (lh - 1.0);  // upper body shift from longer legs (canonical m)
  const double s = bp.height_m / (1.75 + du);
  const double g = bp.girth_scale;
  const double sw = bp.shoulder_width_scale;
  const double ab = bp.arm_abduction_deg * kPi / 180.0;

  Eigen::MatrixX3d jp(kNumStandardJoints, 3);
  auto set = [&](J j, double x, double y, double z) { jp.row(Idx(j)) << x, y, z; };
  set(J::kPelvis, 0, 0, 0.96 + du);
  set(J::kSpine, 0, -0.01, 1.08 + du);
  set(J::kChest, 0, 0, 1.26 + du);
  set(J::kNeck, 0, -0.01, 1.46 + du);
  set(J::kHead, 0, 0, 1.56 + du);
  const double upper_arm = 0.295, forearm = 0.255;
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? -1.0 : 1.0;  // left is -x
    const J sh = side == 0 ? J::kLeftShoulder : J::kRightShoulder;
    const J el = side == 0 ? J::kLeftElbow : J::kRightElbow;
    const J wr = side == 0 ? J::kLeftWrist : J::kRightWrist;
    const Vector3d shoulder(sx * 0.175 * sw, -0.005, 1.42 + du);
    const Vector3d dir(sx * std::sin(ab), 0.0, -std::cos(ab));
    jp.row(Idx(sh)) = shoulder.transpose();
    jp.row(Idx(el)) = (shoulder + upper_arm * dir).transpose();
    jp.row(Idx(wr)) = (shoulder + (upper_arm + forearm) * dir).transpose();
    const J hip = side == 0 ? J::kLeftHip : J::kRightHip;
    const J knee = side == 0 ? J::kLeftKnee : J::kRightKnee;
    const J ankle = side == 0 ? J::kLeftAnkle : J::kRightAnkle;
    const J toe = side == 0 ? J::kLeftToe : J::kRightToe;
    set(hip, sx * 0.095 * g, 0, 0.91 + du);
    set(knee, sx * 0.095 * g, 0.01, 0.49 * lh);
    set(ankle, sx * 0.10 * g, 0, 0.085);
    set(toe, sx * 0.105 * g, 0.12, 0.025);
  }
  jp *= s;

  BodyModel m;
  m.joints = jp;
  const double limb_blend = 0.025 * s, trunk_blend = 0.07 * s;
  m.blend_k = trunk_blend;
  m.bound_margin = 0.05 * s;
  auto P = [&](J j) -> Vector3d { return jp.row(Idx(j)).transpose(); };
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  double blend = trunk_blend;  // for the primitives added next
  auto E = [&](J j, const Vector3d& c, const Vector3d& r, const Eigen::Matrix3d& R) {
    m.prims.push_back(Ellipsoid(Idx(j), s * c, R, s * r));
    m.prims.back().blend = blend;
  };
  auto C = [&](J j, const Vector3d& a, const Vector3d& b, double ra, double rb) {
    m.prims.push_back(Cone(Idx(j), a, b, s * ra, s * rb));
    m.prims.back().blend = blend;
  };
  // Torso, neck, head.
  E(J::kPelvis, {0, -0.01, 0.95 + du}, {0.17 * g, 0.12 * g, 0.11}, I);
  E(J::kSpine, {0, -0.005, 1.10 + du}, {0.15 * g, 0.11 * g, 0.14}, I);
  E(J::kChest, {0, 0.005, 1.29 + du}, {0.17 * g, 0.12 * g, 0.15}, I);
  blend = 0.04 * s;
  C(J::kChest, s * Vector3d(-0.14 * sw, -0.01, 1.40 + du),
    s * Vector3d(0.14 * sw, -0.01, 1.40 + du), 0.055 * g, 0.055 * g);
  C(J::kNeck, s * Vector3d(0, -0.01, 1.40 + du), s * Vector3d(0, 0, 1.58 + du), 0.055 * g,
    0.05 * g);
  E(J::kHead, {0, 0.01, 1.645 + du}, {0.078, 0.098, 0.105}, I);
  // Limbs.
  blend = limb_blend;
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const J sh = left ? J::kLeftShoulder : J::kRightShoulder;
    const J el = left ? J::kLeftElbow : J::kRightElbow;
    const J wr = left ? J::kLeftWrist : J::kRightWrist;
    const J hip = left ? J::kLeftHip : J::kRightHip;
    const J knee = left ? J::kLeftKnee : J::kRightKnee;
    const J ankle = left ? J::kLeftAnkle : J::kRightAnkle;
    const J toe = left ? J::kLeftToe : J::kRightToe;
    C(sh, P(sh), P(el), 0.055 * g, 0.042 * g);
    C(el, P(el), P(wr), 0.040 * g, 0.028 * g);
    const Vector3d along = (P(wr) - P(el)).normalized();
    Eigen::Matrix3d hand;  // columns: along the arm, palm width (front-back), thickness
    hand.col(0) = along;
    hand.col(1) = Vector3d::UnitY();
    hand.col(2) = along.cross(Vector3d::UnitY());
    m.prims.push_back(
        Ellipsoid(Idx(wr), P(wr) + s * 0.085 * along, hand, s * Vector3d(0.095, 0.045, 0.02 * g)));
    m.prims.back().blend = blend;
    C(hip, P(hip), P(knee), 0.09 * g, 0.058 * g);
    C(knee, P(knee), P(ankle), 0.055 * g, 0.037 * g);
    const double ax = P(ankle).x() / s, tx = P(toe).x() / s;
    E(ankle, {ax, 0.03, 0.038}, {0.045 * g, 0.10, 0.038}, I);
    E(toe, {tx, 0.15, 0.025}, {0.042 * g, 0.045, 0.025}, I);
  }
  // Bumps: a seeded sum of plane waves, RMS half the amplitude.
  if (bp.surface_detail_m > 0.0) {
    SplitMix64 rng(bp.seed);
    const int n = 32;
    m.detail_amplitude = bp.surface_detail_m;
    const double a = 0.5 * bp.surface_detail_m / std::sqrt(0.5 * n);
    for (int i = 0; i < n; ++i) {
      // One draw per statement, z first (the order in which gcc evaluates three draws passed as
      // arguments, which the fixtures were generated with), so every compiler builds this body.
      const double dir_z = rng.Normal();
      const double dir_y = rng.Normal();
      const double dir_x = rng.Normal();
      const Vector3d dir = Vector3d(dir_x, dir_y, dir_z).normalized();
      const double wavelength = bp.detail_wavelength_m * (0.6 + 0.8 * rng.Uniform());
      Wave w;
      w.k = dir * (2.0 * kPi / wavelength);
      w.phase = 2.0 * kPi * rng.Uniform();
      w.amplitude = a;
      m.waves.push_back(w);
    }
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Marching tetrahedra on the Freudenthal lattice (6 tetrahedra per cube around the main
// diagonal; the decomposition is the same in every cube, so faces match).

struct Soup {
  std::vector<Vector3d> V;
  std::vector<Eigen::Vector3i> F;
};

Soup Polygonize(const BodyModel& m, double h) {
  Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::infinity());
  Vector3d hi = -lo;
  for (const Primitive& q : m.prims) {
    lo = lo.cwiseMin(q.bound_c - Vector3d::Constant(q.bound_r));
    hi = hi.cwiseMax(q.bound_c + Vector3d::Constant(q.bound_r));
  }
  const double margin = 2.0 * h + m.blend_k + 3.0 * m.detail_amplitude;
  lo -= Vector3d::Constant(margin);
  hi += Vector3d::Constant(margin);
  Vector3d origin;
  int n[3];
  for (int k = 0; k < 3; ++k) {
    origin[k] = std::floor(lo[k] / h) * h;
    n[k] = static_cast<int>(std::ceil((hi[k] - origin[k]) / h)) + 1;
  }
  const int64_t nx = n[0], ny = n[1], nz = n[2];
  auto pos = [&](int64_t i) {
    const int64_t x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
    return Vector3d(origin[0] + x * h, origin[1] + y * h, origin[2] + z * h);
  };
  std::vector<double> f(static_cast<size_t>(nx * ny * nz));
  for (int64_t i = 0; i < nx * ny * nz; ++i) f[i] = m.Field(pos(i));

  Soup soup;
  std::unordered_map<uint64_t, int> edge_vertex;  // lookups only; never iterated
  edge_vertex.reserve(1 << 20);
  auto vertex_on = [&](int64_t ga, int64_t gb) -> int {
    // ga inside (f < 0), gb outside.
    const int64_t lo_i = std::min(ga, gb), hi_i = std::max(ga, gb);
    const uint64_t key = (static_cast<uint64_t>(lo_i) << 32) | static_cast<uint64_t>(hi_i);
    const auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    double t = f[ga] / (f[ga] - f[gb]);
    t = std::clamp(t, 0.02, 0.98);  // keeps lattice vertices apart: no zero-length edges
    const Vector3d pa = pos(ga), pb = pos(gb);
    soup.V.push_back(pa + t * (pb - pa));
    const int id = static_cast<int>(soup.V.size()) - 1;
    edge_vertex.emplace(key, id);
    return id;
  };
  // Corner c of a cube: bit 0 = +x, bit 1 = +y, bit 2 = +z.
  const int64_t corner_offset[8] = {0,       1,           nx,           nx + 1,
                                    nx * ny, nx * ny + 1, nx * ny + nx, nx * ny + nx + 1};
  // Tetrahedra 0 -> e_a -> e_a + e_b -> 7 for the 6 axis orders, positively oriented.
  std::array<std::array<int, 4>, 6> tets;
  {
    const int perms[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    for (int t = 0; t < 6; ++t) {
      const int a = 1 << perms[t][0], b = 1 << perms[t][1];
      tets[t] = {0, a, a | b, 7};
      if (t >= 3) std::swap(tets[t][1], tets[t][2]);  // odd axis order: flip to positive
    }
  }
  auto even = [](std::array<int, 4>& p) {  // make p an even permutation of its slots
    int inv = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) inv += p[i] > p[j];
    if (inv % 2) std::swap(p[2], p[3]);
  };
  for (int64_t z = 0; z + 1 < nz; ++z)
    for (int64_t y = 0; y + 1 < ny; ++y)
      for (int64_t x = 0; x + 1 < nx; ++x) {
        const int64_t base = x + nx * (y + ny * z);
        for (const auto& tet : tets) {
          int64_t gv[4];
          int mask = 0, count = 0;
          for (int k = 0; k < 4; ++k) {
            gv[k] = base + corner_offset[tet[k]];
            if (f[gv[k]] < 0.0) {
              mask |= 1 << k;
              ++count;
            }
          }
          if (count == 0 || count == 4) continue;
          // Slots 0..3 of this positively oriented tetrahedron.
          std::array<int, 4> p;
          std::vector<int> in, out;
          for (int k = 0; k < 4; ++k) (mask >> k & 1 ? in : out).push_back(k);
          auto E = [&](int i, int o) { return vertex_on(gv[i], gv[o]); };
          if (count == 1) {
            p = {in[0], out[0], out[1], out[2]};
            even(p);  // normal of (e_ia, e_ib, e_ic) points away from the inside corner i
            // E adds a vertex the first time it meets an edge, so the three calls are made one
            // per statement, last corner first (the order gcc evaluated them in as arguments,
            // which C++ leaves open): the vertex order, and with it the fixtures, is the same
            // whatever the compiler.
            const int c = E(p[0], p[3]), b = E(p[0], p[2]), a = E(p[0], p[1]);
            soup.F.emplace_back(a, b, c);
          } else if (count == 3) {
            p = {out[0], in[0], in[1], in[2]};
            even(p);  // the same triangle seen from the outside corner: reversed
            const int c = E(p[2], p[0]), b = E(p[3], p[0]), a = E(p[1], p[0]);  // as above
            soup.F.emplace_back(a, b, c);
          } else {
            p = {in[0], in[1], out[0], out[1]};
            even(p);  // quad (e_ik, e_il, e_jl, e_jk) faces from {i, j} to {k, l}
            const int q0 = E(p[0], p[2]), q1 = E(p[0], p[3]), q2 = E(p[1], p[3]),
                      q3 = E(p[1], p[2]);
            // Split along the shorter diagonal.
            if ((soup.V[q0] - soup.V[q2]).squaredNorm() <=
                (soup.V[q1] - soup.V[q3]).squaredNorm()) {
              soup.F.emplace_back(q0, q1, q2);
              soup.F.emplace_back(q0, q2, q3);
            } else {
              soup.F.emplace_back(q0, q1, q3);
              soup.F.emplace_back(q1, q2, q3);
            }
          }
        }
      }
  return soup;
}

// ---------------------------------------------------------------------------------------------
// Decimation (OpenMesh quadric edge collapse; collapses keep the topology).

struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

void Decimate(Soup* soup, int target_faces) {
  if (static_cast<int>(soup->F.size()) <= target_faces) return;
  OMesh mesh;
  std::vector<OMesh::VertexHandle> vh;
  vh.reserve(soup->V.size());
  for (const Vector3d& p : soup->V)
    vh.push_back(mesh.add_vertex(OMesh::Point(p.x(), p.y(), p.z())));
  for (const Eigen::Vector3i& t : soup->F)
    if (!mesh.add_face(vh[t[0]], vh[t[1]], vh[t[2]]).is_valid())
      throw std::runtime_error("GenerateBody: marching tetrahedra produced a non-manifold face");
  mesh.request_face_normals();
  mesh.update_face_normals();
  using Dec = OpenMesh::Decimater::DecimaterT<OMesh>;
  Dec dec(mesh);
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle flipping;
  dec.add(quadric);
  dec.add(flipping);
  dec.module(quadric).unset_max_err();
  dec.module(flipping).set_max_normal_deviation(45.0);
  if (!dec.initialize()) throw std::runtime_error("GenerateBody: decimater did not initialize");
  dec.decimate_to_faces(0, static_cast<size_t>(target_faces));
  mesh.garbage_collection();
  soup->V.clear();
  soup->F.clear();
  for (const auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    soup->V.emplace_back(p[0], p[1], p[2]);
  }
  for (const auto fh : mesh.faces()) {
    Eigen::Vector3i t;
    int k = 0;
    for (const auto v : mesh.fv_range(fh)) t[k++] = v.idx();
    soup->F.push_back(t);
  }
}

// Edge flips towards a Delaunay triangulation where two faces are nearly coplanar (the surface
// is kept; slivers left by decimation become well-shaped). Edges in index order: deterministic.
int DelaunayFlips(Soup* soup) {
  OMesh mesh;
  std::vector<OMesh::VertexHandle> vh;
  vh.reserve(soup->V.size());
  for (const Vector3d& p : soup->V)
    vh.push_back(mesh.add_vertex(OMesh::Point(p.x(), p.y(), p.z())));
  for (const Eigen::Vector3i& t : soup->F) mesh.add_face(vh[t[0]], vh[t[1]], vh[t[2]]);
  auto P = [&](OMesh::VertexHandle v) {
    const auto& q = mesh.point(v);
    return Vector3d(q[0], q[1], q[2]);
  };
  auto angle = [](const Vector3d& u, const Vector3d& v) {
    return std::atan2(u.cross(v).norm(), u.dot(v));
  };
  const double cos_max_dihedral = std::cos(25.0 * kPi / 180.0);
  int flips = 0;
  for (int pass = 0; pass < 3; ++pass) {
    int pass_flips = 0;
    for (const auto e : mesh.edges()) {
      if (!mesh.is_flip_ok(e)) continue;
      const auto h0 = mesh.halfedge_handle(e, 0), h1 = mesh.halfedge_handle(e, 1);
      const Vector3d a = P(mesh.from_vertex_handle(h0)), b = P(mesh.to_vertex_handle(h0));
      const Vector3d c = P(mesh.to_vertex_handle(mesh.next_halfedge_handle(h0)));
      const Vector3d d = P(mesh.to_vertex_handle(mesh.next_halfedge_handle(h1)));
      // Faces (a, b, c) and (b, a, d).
      const Vector3d n0 = (b - a).cross(c - a), n1 = (a - b).cross(d - b);
      if (n0.norm() < 1e-20 || n1.norm() < 1e-20) continue;
      if (n0.normalized().dot(n1.normalized()) < cos_max_dihedral) continue;
      if (angle(a - c, b - c) + angle(a - d, b - d) <= kPi + 1e-9) continue;
      // New faces (c, a, d) and (c, d, b) must face the same way as the old ones.
      const Vector3d navg = (n0.normalized() + n1.normalized()).normalized();
      const Vector3d m0 = (a - c).cross(d - c), m1 = (d - c).cross(b - c);
      if (m0.dot(navg) <= 0.0 || m1.dot(navg) <= 0.0) continue;
      mesh.flip(e);
      ++pass_flips;
    }
    flips += pass_flips;
    if (pass_flips == 0) break;
  }
  soup->F.clear();
  for (const auto fh : mesh.faces()) {
    Eigen::Vector3i t;
    int k = 0;
    for (const auto v : mesh.fv_range(fh)) t[k++] = v.idx();
    soup->F.push_back(t);
  }
  return flips;
}

// ---------------------------------------------------------------------------------------------
// Relaxation: tangential uniform-Laplacian steps, each vertex projected back onto the surface.

// Newton steps onto the zero set; *normal (if given) gets the unit gradient near the result.
Vector3d Project(const BodyModel& m, Vector3d p, double eps, double max_step,
                 Vector3d* normal = nullptr) {
  Vector3d g = Vector3d::UnitZ();
  for (int it = 0; it < 4; ++it) {
    const double f = m.Field(p);
    g = m.GradientFrom(p, f, eps);
    const double g2 = g.squaredNorm();
    if (g2 < 1e-12) break;
    if (std::abs(f) < 1e-7) break;
    Vector3d step = f * g / g2;
    if (step.norm() > max_step) step *= max_step / step.norm();
    p -= step;
  }
  if (normal) *normal = g.normalized();
  return p;
}

std::vector<std::vector<int>> Neighbours(const Soup& s) {
  std::vector<std::vector<int>> nb(s.V.size());
  for (const Eigen::Vector3i& t : s.F)
    for (int k = 0; k < 3; ++k) {
      nb[t[k]].push_back(t[(k + 1) % 3]);
      nb[t[k]].push_back(t[(k + 2) % 3]);
    }
  for (auto& n : nb) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  return nb;
}

void Relax(const BodyModel& m, Soup* s, int iterations, double h) {
  const std::vector<std::vector<int>> nb = Neighbours(*s);
  const double eps = 1e-5;
  // Start on the surface.
  std::vector<Vector3d> normals(s->V.size());
  for (size_t i = 0; i < s->V.size(); ++i) s->V[i] = Project(m, s->V[i], eps, h, &normals[i]);
  for (int it = 0; it < iterations; ++it) {
    std::vector<Vector3d> next(s->V.size());
    for (size_t i = 0; i < s->V.size(); ++i) {
      const Vector3d& p = s->V[i];
      Vector3d c = Vector3d::Zero();
      for (int j : nb[i]) c += s->V[j];
      c /= static_cast<double>(nb[i].size());
      const Vector3d& n = normals[i];
      Vector3d d = c - p;
      d -= n * n.dot(d);
      next[i] = Project(m, p + 0.5 * d, eps, h, &normals[i]);
    }
    s->V.swap(next);
  }
  // Untangle: a vertex of a face whose normal opposes the surface normals (field gradients) at
  // its vertices moves to the
  // projected centroid of its neighbours, until no face is inverted (or 20 sweeps).
  for (int sweep = 0; sweep < 20; ++sweep) {
    std::vector<int> bad;
    for (const Eigen::Vector3i& t : s->F) {
      const Vector3d& a = s->V[t[0]];
      const Vector3d& b = s->V[t[1]];
      const Vector3d& c = s->V[t[2]];
      const Vector3d vertex_normals = m.Gradient(a, eps).normalized() +
                                      m.Gradient(b, eps).normalized() +
                                      m.Gradient(c, eps).normalized();
      if ((b - a).cross(c - a).dot(vertex_normals) <= 0.0)
        bad.insert(bad.end(), {t[0], t[1], t[2]});
    }
    if (bad.empty()) break;
    std::sort(bad.begin(), bad.end());
    bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
    for (int i : bad) {
      Vector3d c = Vector3d::Zero();
      for (int j : nb[i]) c += s->V[j];
      s->V[i] = Project(m, c / static_cast<double>(nb[i].size()), eps, h);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Topology: closed, consistently oriented 2-manifold, one component, Euler characteristic 2.

std::string TopologyProblem(const Soup& s) {
  const int nv = static_cast<int>(s.V.size());
  std::vector<std::pair<int64_t, int>> directed;  // (a * nv + b, count)
  std::vector<int64_t> keys;
  keys.reserve(s.F.size() * 3);
  for (const Eigen::Vector3i& t : s.F)
    for (int k = 0; k < 3; ++k) keys.push_back(int64_t{t[k]} * nv + t[(k + 1) % 3]);
  std::sort(keys.begin(), keys.end());
  for (size_t i = 1; i < keys.size(); ++i)
    if (keys[i] == keys[i - 1]) return "a directed edge is used twice (orientation or manifold)";
  for (int64_t key : keys) {
    const int64_t a = key / nv, b = key % nv;
    if (!std::binary_search(keys.begin(), keys.end(), b * nv + a)) return "open boundary edge";
  }
  const int64_t edges = static_cast<int64_t>(keys.size()) / 2;
  // Components by union-find.
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<char> used(nv, 0);
  for (const Eigen::Vector3i& t : s.F)
    for (int k = 0; k < 3; ++k) {
      used[t[k]] = 1;
      parent[find(t[k])] = find(t[(k + 1) % 3]);
    }
  int components = 0;
  for (int i = 0; i < nv; ++i) {
    if (!used[i]) return "unreferenced vertex";
    if (find(i) == i) ++components;
  }
  if (components != 1) return std::to_string(components) + " components";
  const int64_t euler = nv - edges + static_cast<int64_t>(s.F.size());
  if (euler != 2) return "Euler characteristic " + std::to_string(euler) + " (genus > 0)";
  return "";
}

}  // namespace

void BodyParams::Check() const {
  auto bad = [](const std::string& what) { throw std::invalid_argument("BodyParams: " + what); };
  if (!(height_m >= 1.0 && height_m <= 2.3)) bad("height_m must be in [1, 2.3]");
  if (!(girth_scale >= 0.7 && girth_scale <= 1.4)) bad("girth_scale must be in [0.7, 1.4]");
  if (!(shoulder_width_scale >= 0.8 && shoulder_width_scale <= 1.25))
    bad("shoulder_width_scale must be in [0.8, 1.25]");
  if (!(leg_length_scale >= 0.85 && leg_length_scale <= 1.15))
    bad("leg_length_scale must be in [0.85, 1.15]");
  if (!(arm_abduction_deg >= 35.0 && arm_abduction_deg <= 75.0))
    bad("arm_abduction_deg must be in [35, 75] (arms clear of the torso)");
  if (!(grid_spacing_m >= 0.004 && grid_spacing_m <= 0.025))
    bad("grid_spacing_m must be in [0.004, 0.025]");
  if (target_triangles < 500 || target_triangles % 2) bad("target_triangles must be even, >= 500");
  if (relax_iterations < 0 || relax_iterations > 100) bad("relax_iterations must be in [0, 100]");
  if (!(surface_detail_m >= 0.0 && surface_detail_m <= 0.005))
    bad("surface_detail_m must be in [0, 0.005]");
  if (!(detail_wavelength_m >= 0.02 && detail_wavelength_m <= 0.2))
    bad("detail_wavelength_m must be in [0.02, 0.2]");
  if (!(skin_falloff_m > 0.002 && skin_falloff_m <= 0.05))
    bad("skin_falloff_m must be in (0.002, 0.05]");
}

BodyParams BodyParams::Template() { return BodyParams(); }

BodyParams BodyParams::Scan() {
  BodyParams p;
  p.height_m = 1.84;
  p.girth_scale = 1.08;
  p.shoulder_width_scale = 1.05;
  p.leg_length_scale = 1.03;
  p.grid_spacing_m = 0.015;
  p.target_triangles = 30000;
  p.relax_iterations = 6;
  p.surface_detail_m = 0.002;
  p.detail_wavelength_m = 0.05;
  p.seed = 20261213;
  return p;
}

std::string BodyReport::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "body: %d triangles (%d from marching tetrahedra), %d vertices, height %.3f m, "
                "volume %.4f m^3, %d inverted faces; %.2f s (polygonize %.2f, decimate %.2f, "
                "relax %.2f, skin %.2f)",
                triangles, lattice_triangles, vertices, height_m, volume_m3, inverted_faces,
                total_seconds, polygonize_seconds, decimate_seconds, relax_seconds, skin_seconds);
  return buf;
}

Skeleton BodySkeleton(const BodyParams& params) {
  params.Check();
  return MakeStandardSkeleton(BuildModel(params).joints);
}

SkinnedMesh GenerateBody(const BodyParams& params, BodyReport* report) {
  params.Check();
  BodyReport rep;
  const auto t0 = Clock::now();
  const BodyModel model = BuildModel(params);
  Soup soup = Polygonize(model, params.grid_spacing_m);
  const auto t1 = Clock::now();
  rep.polygonize_seconds = Seconds(t0, t1);
  rep.lattice_triangles = static_cast<int>(soup.F.size());
  if (const std::string problem = TopologyProblem(soup); !problem.empty())
    throw std::runtime_error(
        "GenerateBody: polygonized surface is not a closed genus-0 "
        "2-manifold: " +
        problem);
  Decimate(&soup, params.target_triangles);
  const auto t2 = Clock::now();
  rep.decimate_seconds = Seconds(t1, t2);
  // Alternate flips and relaxation sweeps.
  constexpr int kRounds = 3;
  for (int round = 0; round < kRounds; ++round) {
    DelaunayFlips(&soup);
    const int sweeps =
        params.relax_iterations * (round + 1) / kRounds - params.relax_iterations * round / kRounds;
    Relax(model, &soup, sweeps, params.grid_spacing_m);
  }
  const auto t3 = Clock::now();
  rep.relax_seconds = Seconds(t2, t3);
  if (const std::string problem = TopologyProblem(soup); !problem.empty())
    throw std::runtime_error(
        "GenerateBody: decimated surface is not a closed genus-0 "
        "2-manifold: " +
        problem);

  for (const Eigen::Vector3i& t : soup.F) {
    const Vector3d& a = soup.V[t[0]];
    const Vector3d& b = soup.V[t[1]];
    const Vector3d& c = soup.V[t[2]];
    const Vector3d normal = (b - a).cross(c - a);
    const Vector3d vertex_normals = model.Gradient(a, 1e-5).normalized() +
                                    model.Gradient(b, 1e-5).normalized() +
                                    model.Gradient(c, 1e-5).normalized();
    if (normal.dot(vertex_normals) <= 0.0) ++rep.inverted_faces;
  }

  SkinnedMesh out;
  const int nv = static_cast<int>(soup.V.size());
  out.mesh.V.resize(nv, 3);
  for (int i = 0; i < nv; ++i) out.mesh.V.row(i) = soup.V[i].transpose();
  out.mesh.F.resize(static_cast<Eigen::Index>(soup.F.size()), 3);
  for (size_t f = 0; f < soup.F.size(); ++f)
    out.mesh.F.row(static_cast<Eigen::Index>(f)) = soup.F[f].transpose();

  // Labels and weights from the segments' own (unblended) distances.
  const double tau = params.skin_falloff_m * params.height_m / 1.75;
  out.labels.resize(nv);
  out.weight_joints.setConstant(nv, kMaxSkinInfluences, -1);
  out.weights.setZero(nv, kMaxSkinInfluences);
  std::array<double, kNumStandardJoints> d;
  std::array<int, kNumStandardJoints> order;
  std::array<double, kNumStandardJoints> e;
  for (int i = 0; i < nv; ++i) {
    model.SegmentDistances(soup.V[i], &d);
    const double dmin = *std::min_element(d.begin(), d.end());
    for (int j = 0; j < kNumStandardJoints; ++j) e[j] = std::exp(-(d[j] - dmin) / tau);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return d[a] < d[b];  // ties keep the joint order
    });
    out.labels[i] = order[0];
    // Subtracting the 5th weight keeps the weights continuous where the top 4 change; weights
    // under kMinWeight (relative) are dropped, a jump of at most 1e-4 in a weight.
    constexpr double kMinWeight = 1e-4;
    const double e5 = e[order[kMaxSkinInfluences]];
    double top = 0.0;
    for (int k = 0; k < kMaxSkinInfluences; ++k) top += e[order[k]] - e5;
    double sum = 0.0;
    int kept = 0;
    for (int k = 0; k < kMaxSkinInfluences; ++k) {
      const double w = e[order[k]] - e5;
      if (!(w > kMinWeight * top)) break;  // sorted: the rest are smaller
      sum += w;
      ++kept;
    }
    if (kept == 0 || !(sum > 0.0)) {
      out.weight_joints(i, 0) = order[0];
      out.weights(i, 0) = 1.0;
      continue;
    }
    for (int k = 0; k < kept; ++k) {
      out.weight_joints(i, k) = order[k];
      out.weights(i, k) = (e[order[k]] - e5) / sum;
    }
  }
  const auto t4 = Clock::now();
  rep.skin_seconds = Seconds(t3, t4);

  // Put the soles on the floor exactly.
  const double min_z = out.mesh.V.col(2).minCoeff();
  out.mesh.V.col(2).array() -= min_z;
  Eigen::MatrixX3d joints = model.joints;
  joints.col(2).array() -= min_z;
  out.skeleton = MakeStandardSkeleton(joints);
  out.Check();

  rep.triangles = static_cast<int>(out.mesh.F.rows());
  rep.vertices = nv;
  rep.height_m = out.mesh.V.col(2).maxCoeff();
  double vol = 0.0;
  for (Eigen::Index f = 0; f < out.mesh.F.rows(); ++f) {
    const Vector3d a = out.mesh.V.row(out.mesh.F(f, 0)).transpose();
    const Vector3d b = out.mesh.V.row(out.mesh.F(f, 1)).transpose();
    const Vector3d c = out.mesh.V.row(out.mesh.F(f, 2)).transpose();
    vol += a.dot(b.cross(c)) / 6.0;
  }
  rep.volume_m3 = vol;
  rep.total_seconds = Seconds(t0, Clock::now());
  if (report) *report = rep;
  return out;
}

}  // namespace mvcap
