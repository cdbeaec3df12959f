#include "deform/bvh.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mvcap {
namespace {

// Most frames a BVH may declare: 10 million is 23 hours at 120 fps.
constexpr double kMaxBvhFrames = 1e7;

// Whitespace tokenizer that tracks line numbers ("{" and "}" are tokens; ':' ends "Frames:").
class Tokenizer {
 public:
  explicit Tokenizer(std::istream& in) : in_(in) {}
  bool Next(std::string* token) {
    token->clear();
    int c;
    while ((c = in_.get()) != EOF) {
      if (c == '\n') ++line_;
      if (std::isspace(c)) {
        if (!token->empty()) return true;
        continue;
      }
      if ((c == '{' || c == '}') && token->empty()) {
        token->push_back(static_cast<char>(c));
        return true;
      }
      if (c == '{' || c == '}') {
        in_.unget();
        return true;
      }
      token->push_back(static_cast<char>(c));
    }
    return !token->empty();
  }
  int line() const { return line_; }

 private:
  std::istream& in_;
  int line_ = 1;
};

bool ParseDouble(const std::string& s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(*v);
}

}  // namespace

std::vector<Eigen::Isometry3d> BvhMotion::WorldFromJoint(int frame) const {
  if (frame < 0 || frame >= num_frames())
    throw std::invalid_argument("BvhMotion::WorldFromJoint: frame out of range");
  std::vector<Eigen::Isometry3d> out(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    const Joint& joint = joints[j];
    Eigen::Vector3d t = joint.offset;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const double v = values(frame, joint.first_channel + static_cast<int>(c));
      const int kind = joint.channels[c];
      if (kind < 3)
        t[kind] += v;
      else
        R = R * Eigen::AngleAxisd(v * M_PI / 180.0, Eigen::Vector3d::Unit(kind - 3)).toRotationMatrix();
    }
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.linear() = R;
    local.translation() = t;
    out[j] = joint.parent < 0 ? local : out[joint.parent] * local;
  }
  return out;
}

bool ReadBvh(const std::string& path, BvhMotion* motion, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open BVH file";
    return false;
  }
  in.seekg(0, std::ios::end);
  const int64_t file_size = static_cast<int64_t>(in.tellg());
  in.seekg(0, std::ios::beg);
  Tokenizer tok(in);
  BvhMotion m;
  std::string t;
  auto fail = [&](const std::string& what) {
    *error = path + ":" + std::to_string(tok.line()) + ": " + what;
    return false;
  };
  if (!tok.Next(&t) || t != "HIERARCHY") return fail("expected HIERARCHY");
  std::vector<int> stack;
  int num_channels = 0;
  int pending = -1;  // joint whose '{' is expected
  while (tok.Next(&t)) {
    if (t == "ROOT" || t == "JOINT" || t == "End") {
      if (t == "ROOT" && !m.joints.empty() && stack.empty()) return fail("a second ROOT is not supported");
      if (t != "ROOT" && stack.empty()) return fail(t + " outside a joint");
      BvhMotion::Joint joint;
      if (!tok.Next(&joint.name)) return fail("missing joint name");
      if (t == "End") {
        joint.end_site = true;
        joint.name = m.joints[stack.back()].name + "_end";
      }
      joint.parent = stack.empty() ? -1 : stack.back();
      m.joints.push_back(joint);
      pending = static_cast<int>(m.joints.size()) - 1;
    } else if (t == "{") {
      if (pending < 0) return fail("unexpected '{'");
      stack.push_back(pending);
      pending = -1;
    } else if (t == "}") {
      if (stack.empty()) return fail("unbalanced '}'");
      stack.pop_back();
      if (stack.empty()) {
        // Hierarchy done; expect MOTION.
        if (!tok.Next(&t) || t != "MOTION") return fail("expected MOTION after the hierarchy");
        break;
      }
    } else if (t == "OFFSET") {
      if (stack.empty()) return fail("OFFSET outside a joint");
      for (int k = 0; k < 3; ++k) {
        std::string v;
        if (!tok.Next(&v) || !ParseDouble(v, &m.joints[stack.back()].offset[k]))
          return fail("OFFSET needs 3 numbers");
      }
    } else if (t == "CHANNELS") {
      if (stack.empty()) return fail("CHANNELS outside a joint");
      std::string v;
      double count;
      if (!tok.Next(&v) || !ParseDouble(v, &count) || count < 0 || count > 6)
        return fail("CHANNELS needs a count in 0..6");
      BvhMotion::Joint& joint = m.joints[stack.back()];
      joint.first_channel = num_channels;
      for (int c = 0; c < static_cast<int>(count); ++c) {
        if (!tok.Next(&v)) return fail("missing channel name");
        static const char* kNames[6] = {"Xposition", "Yposition", "Zposition",
                                        "Xrotation", "Yrotation", "Zrotation"};
        int kind = -1;
        for (int k = 0; k < 6; ++k)
          if (v == kNames[k]) kind = k;
        if (kind < 0) return fail("unknown channel '" + v + "'");
        joint.channels.push_back(kind);
      }
      num_channels += static_cast<int>(count);
    } else {
      return fail("unexpected token '" + t + "'");
    }
  }
  if (m.joints.empty()) return fail("no joints");
  if (num_channels == 0) return fail("no joint has CHANNELS");
  if (t != "MOTION") return fail("missing MOTION section");
  std::string v;
  double frames = 0;
  if (!tok.Next(&t) || t != "Frames:" || !tok.Next(&v) || !ParseDouble(v, &frames) || frames < 0)
    return fail("expected 'Frames: N'");
  const std::string frames_token = v;
  if (!tok.Next(&t) || t != "Frame" || !tok.Next(&t) || t != "Time:" || !tok.Next(&v) ||
      !ParseDouble(v, &m.frame_time_s) || !(m.frame_time_s > 0))
    return fail("expected 'Frame Time: seconds'");
  if (frames != std::floor(frames) || frames > kMaxBvhFrames)
    return fail("'Frames: " + frames_token + "' is not a frame count in 0.." +
                std::to_string(static_cast<int64_t>(kMaxBvhFrames)));
  // Every value takes at least two bytes (a digit and a separator): a count the rest of the file
  // cannot hold is refused before the frames x channels matrix is allocated.
  const double remaining_bytes = static_cast<double>(file_size - static_cast<int64_t>(in.tellg()));
  if (frames * num_channels * 2 > remaining_bytes + 1)
    return fail("'Frames: " + frames_token + "' x " + std::to_string(num_channels) +
                " channels cannot fit in the " + std::to_string(static_cast<int64_t>(remaining_bytes)) +
                " bytes left in the file (truncated file or wrong frame count)");
  const int F = static_cast<int>(frames);
  m.values.resize(F, num_channels);
  for (int f = 0; f < F; ++f)
    for (int c = 0; c < num_channels; ++c) {
      if (!tok.Next(&v))
        return fail("file ends in frame " + std::to_string(f) + " of " + std::to_string(F) +
                    " (truncated)");
      if (!ParseDouble(v, &m.values(f, c)))
        return fail("frame " + std::to_string(f) + ": bad number '" + v + "'");
    }
  if (tok.Next(&v)) return fail("more values than Frames x channels");
  *motion = std::move(m);
  return true;
}

void BoneTemplateOptions::Check() const {
  if (sides < 3) throw std::invalid_argument("BoneTemplateOptions: sides < 3");
  if (!(radius_m > 0) || !(scale > 0))
    throw std::invalid_argument("BoneTemplateOptions: radius and scale must be > 0");
  if (!(world_from_file.transpose() * world_from_file).isIdentity(1e-9) ||
      world_from_file.determinant() < 0)
    throw std::invalid_argument("BoneTemplateOptions: world_from_file is not a rotation");
}

Eigen::MatrixX3d BvhJointPositions(const BvhMotion& motion, int frame,
                                   const BoneTemplateOptions& options) {
  options.Check();
  const auto T = motion.WorldFromJoint(frame);
  Eigen::MatrixX3d P(static_cast<Eigen::Index>(T.size()), 3);
  for (size_t j = 0; j < T.size(); ++j)
    P.row(j) = (options.world_from_file * (options.scale * T[j].translation())).transpose();
  return P;
}

void BoneTemplate(const BvhMotion& motion, const std::vector<int>& frames, int reference_frame,
                  const BoneTemplateOptions& options, Eigen::MatrixX3d* V_rest,
                  Eigen::MatrixX3i* F, std::vector<int>* labels,
                  std::vector<Eigen::MatrixX3d>* frame_vertices) {
  options.Check();
  const auto ref = motion.WorldFromJoint(reference_frame);
  // Bones in the parent joint's frame at the reference pose.
  struct Bone {
    int parent, child;
    std::vector<Eigen::Vector3d> points_in_parent;  // file units
  };
  std::vector<Bone> bones;
  std::vector<Eigen::Vector3i> tris;
  int nv = 0;
  const int S = options.sides;
  for (size_t j = 0; j < motion.joints.size(); ++j) {
    const int p = motion.joints[j].parent;
    if (p < 0) continue;
    const Eigen::Vector3d a = ref[p].translation(), b = ref[j].translation();
    const double length = (b - a).norm();
    if (!(length * options.scale > 1e-4)) continue;  // coincident joints (CMU's hip joints)
    const double r = std::min(options.radius_m / options.scale, 0.2 * length);
    const Eigen::Vector3d axis = (b - a) / length;
    const Eigen::Vector3d u = axis.unitOrthogonal(), w = axis.cross(u);
    Bone bone{p, static_cast<int>(j), {}};
    for (int end = 0; end < 2; ++end)
      for (int s = 0; s < S; ++s) {
        const double ang = 2 * M_PI * s / S;
        const Eigen::Vector3d x = (end ? b : a) + r * (std::cos(ang) * u + std::sin(ang) * w);
        bone.points_in_parent.push_back(ref[p].inverse() * x);
      }
    bone.points_in_parent.push_back(ref[p].inverse() * a);  // cap centres
    bone.points_in_parent.push_back(ref[p].inverse() * b);
    for (int s = 0; s < S; ++s) {
      const int s1 = (s + 1) % S;
      tris.emplace_back(nv + s, nv + s1, nv + S + s1);
      tris.emplace_back(nv + s, nv + S + s1, nv + S + s);
      tris.emplace_back(nv + 2 * S, nv + s1, nv + s);
      tris.emplace_back(nv + 2 * S + 1, nv + S + s, nv + S + s1);
    }
    nv += 2 * S + 2;
    bones.push_back(std::move(bone));
  }
  F->resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) F->row(i) = tris[i].transpose();
  auto pose = [&](const std::vector<Eigen::Isometry3d>& T) {
    Eigen::MatrixX3d V(nv, 3);
    int i = 0;
    for (const Bone& bone : bones)
      for (const Eigen::Vector3d& p : bone.points_in_parent)
        V.row(i++) = (options.world_from_file * (options.scale * (T[bone.parent] * p))).transpose();
    return V;
  };
  *V_rest = pose(ref);
  labels->clear();
  for (const Bone& bone : bones) labels->insert(labels->end(), 2 * S + 2, bone.parent);
  frame_vertices->clear();
  for (int f : frames) frame_vertices->push_back(pose(motion.WorldFromJoint(f)));
}

}  // namespace mvcap
