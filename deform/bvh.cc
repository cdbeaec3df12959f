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

// Reads a BVH file's two sections, HIERARCHY and MOTION, into a BvhMotion; every error names
// the file and the line the tokenizer has reached.
class BvhParser {
 public:
  BvhParser(std::istream& in, int64_t file_size, const std::string& path, std::string* error)
      : in_(in), tok_(in), file_size_(file_size), path_(path), error_(error) {}

  /// Reads "HIERARCHY", the joint tree and the "MOTION" keyword: joints, offsets and channels
  /// into `m` (channels numbered in file order). False with the error set on bad input.
  bool ParseHierarchy(BvhMotion* m) {
    std::string t;
    if (!tok_.Next(&t) || t != "HIERARCHY") return Fail("expected HIERARCHY");
    while (tok_.Next(&t)) {
      bool ok = true;
      if (t == "ROOT" || t == "JOINT" || t == "End") {
        ok = ParseJointStart(t, m);
      } else if (t == "{") {
        if (pending_ < 0) return Fail("unexpected '{'");
        stack_.push_back(pending_);
        pending_ = -1;
      } else if (t == "}") {
        if (stack_.empty()) return Fail("unbalanced '}'");
        stack_.pop_back();
        if (stack_.empty()) {
          // Hierarchy done; expect MOTION.
          if (!tok_.Next(&t) || t != "MOTION") return Fail("expected MOTION after the hierarchy");
          break;
        }
      } else if (t == "OFFSET") {
        ok = ParseOffset(m);
      } else if (t == "CHANNELS") {
        ok = ParseChannels(m);
      } else {
        return Fail("unexpected token '" + t + "'");
      }
      if (!ok) return false;
    }
    if (m->joints.empty()) return Fail("no joints");
    if (num_channels_ == 0) return Fail("no joint has CHANNELS");
    if (t != "MOTION") return Fail("missing MOTION section");
    return true;
  }

  /// Reads the MOTION section after its keyword: "Frames: N", "Frame Time: seconds" and the
  /// frames x channels values into `m`. Refuses a frame count the rest of the file cannot hold
  /// before allocating, and any value after the last frame.
  bool ParseMotion(BvhMotion* m) {
    std::string t, v;
    double frames = 0;
    if (!tok_.Next(&t) || t != "Frames:" || !tok_.Next(&v) || !ParseDouble(v, &frames) ||
        frames < 0)
      return Fail("expected 'Frames: N'");
    const std::string frames_token = v;
    if (!tok_.Next(&t) || t != "Frame" || !tok_.Next(&t) || t != "Time:" || !tok_.Next(&v) ||
        !ParseDouble(v, &m->frame_time_s) || !(m->frame_time_s > 0))
      return Fail("expected 'Frame Time: seconds'");
    if (frames != std::floor(frames) || frames > kMaxBvhFrames)
      return Fail("'Frames: " + frames_token + "' is not a frame count in 0.." +
                  std::to_string(static_cast<int64_t>(kMaxBvhFrames)));
    if (!CheckFramesFit(frames, frames_token)) return false;
    return ParseFrameValues(static_cast<int>(frames), m);
  }

 private:
  // A ROOT, JOINT or End keyword (`kind`) and the joint's name: appends the joint as a child of
  // the open one; its '{' comes next.
  bool ParseJointStart(const std::string& kind, BvhMotion* m) {
    if (kind == "ROOT" && !m->joints.empty() && stack_.empty())
      return Fail("a second ROOT is not supported");
    if (kind != "ROOT" && stack_.empty()) return Fail(kind + " outside a joint");
    BvhMotion::Joint joint;
    if (!tok_.Next(&joint.name)) return Fail("missing joint name");
    if (kind == "End") {
      joint.end_site = true;
      joint.name = m->joints[stack_.back()].name + "_end";
    }
    joint.parent = stack_.empty() ? -1 : stack_.back();
    m->joints.push_back(joint);
    pending_ = static_cast<int>(m->joints.size()) - 1;
    return true;
  }

  // "OFFSET x y z" of the open joint (file units).
  bool ParseOffset(BvhMotion* m) {
    if (stack_.empty()) return Fail("OFFSET outside a joint");
    for (int k = 0; k < 3; ++k) {
      std::string v;
      if (!tok_.Next(&v) || !ParseDouble(v, &m->joints[stack_.back()].offset[k]))
        return Fail("OFFSET needs 3 numbers");
    }
    return true;
  }

  // "CHANNELS n name..." of the open joint: its channels (0-2 position, 3-5 rotation about x, y,
  // z) numbered on from the channels of the joints before it.
  bool ParseChannels(BvhMotion* m) {
    if (stack_.empty()) return Fail("CHANNELS outside a joint");
    std::string v;
    double count;
    if (!tok_.Next(&v) || !ParseDouble(v, &count) || count < 0 || count > 6)
      return Fail("CHANNELS needs a count in 0..6");
    BvhMotion::Joint& joint = m->joints[stack_.back()];
    joint.first_channel = num_channels_;
    for (int c = 0; c < static_cast<int>(count); ++c) {
      if (!tok_.Next(&v)) return Fail("missing channel name");
      static const char* kNames[6] = {"Xposition", "Yposition", "Zposition",
                                      "Xrotation", "Yrotation", "Zrotation"};
      int kind = -1;
      for (int k = 0; k < 6; ++k)
        if (v == kNames[k]) kind = k;
      if (kind < 0) return Fail("unknown channel '" + v + "'");
      joint.channels.push_back(kind);
    }
    num_channels_ += static_cast<int>(count);
    return true;
  }

  // Every value takes at least two bytes (a digit and a separator): a count the rest of the file
  // cannot hold is refused before the frames x channels matrix is allocated.
  bool CheckFramesFit(double frames, const std::string& frames_token) {
    const double remaining_bytes =
        static_cast<double>(file_size_ - static_cast<int64_t>(in_.tellg()));
    if (frames * num_channels_ * 2 > remaining_bytes + 1)
      return Fail("'Frames: " + frames_token + "' x " + std::to_string(num_channels_) +
                  " channels cannot fit in the " +
                  std::to_string(static_cast<int64_t>(remaining_bytes)) +
                  " bytes left in the file (truncated file or wrong frame count)");
    return true;
  }

  // The F x channels values, frame by frame, and nothing after them.
  bool ParseFrameValues(int F, BvhMotion* m) {
    std::string v;
    m->values.resize(F, num_channels_);
    for (int f = 0; f < F; ++f)
      for (int c = 0; c < num_channels_; ++c) {
        if (!tok_.Next(&v))
          return Fail("file ends in frame " + std::to_string(f) + " of " + std::to_string(F) +
                      " (truncated)");
        if (!ParseDouble(v, &m->values(f, c)))
          return Fail("frame " + std::to_string(f) + ": bad number '" + v + "'");
      }
    if (tok_.Next(&v)) return Fail("more values than Frames x channels");
    return true;
  }

  bool Fail(const std::string& what) {
    *error_ = path_ + ":" + std::to_string(tok_.line()) + ": " + what;
    return false;
  }

  std::istream& in_;
  Tokenizer tok_;
  const int64_t file_size_;
  const std::string& path_;
  std::string* error_;
  std::vector<int> stack_;  // open joints, innermost last
  int num_channels_ = 0;
  int pending_ = -1;  // joint whose '{' is expected
};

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
        R = R *
            Eigen::AngleAxisd(v * M_PI / 180.0, Eigen::Vector3d::Unit(kind - 3)).toRotationMatrix();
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
  BvhParser parser(in, file_size, path, error);
  BvhMotion m;
  if (!parser.ParseHierarchy(&m) || !parser.ParseMotion(&m)) return false;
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
                  const BoneTemplateOptions& options, Eigen::MatrixX3d* V_rest, Eigen::MatrixX3i* F,
                  std::vector<int>* labels, std::vector<Eigen::MatrixX3d>* frame_vertices) {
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
  const int rings = options.middle_ring ? 3 : 2;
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
    // Rings at both ends (and half-way with middle_ring).
    for (int k = 0; k < rings; ++k)
      for (int s = 0; s < S; ++s) {
        const double ang = 2 * M_PI * s / S;
        const Eigen::Vector3d c = k == 0 ? a : k == rings - 1 ? b : Eigen::Vector3d(0.5 * (a + b));
        const Eigen::Vector3d x = c + r * (std::cos(ang) * u + std::sin(ang) * w);
        bone.points_in_parent.push_back(ref[p].inverse() * x);
      }
    bone.points_in_parent.push_back(ref[p].inverse() * a);  // cap centres
    bone.points_in_parent.push_back(ref[p].inverse() * b);
    const int first_cap = nv + rings * S, last_ring = nv + (rings - 1) * S;
    for (int s = 0; s < S; ++s) {
      const int s1 = (s + 1) % S;
      for (int k = 0; k + 1 < rings; ++k) {
        const int lo = nv + k * S, hi = nv + (k + 1) * S;
        tris.emplace_back(lo + s, lo + s1, hi + s1);
        tris.emplace_back(lo + s, hi + s1, hi + s);
      }
      tris.emplace_back(first_cap, nv + s1, nv + s);
      tris.emplace_back(first_cap + 1, last_ring + s, last_ring + s1);
    }
    nv += rings * S + 2;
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
  for (const Bone& bone : bones) labels->insert(labels->end(), rings * S + 2, bone.parent);
  frame_vertices->clear();
  for (int f : frames) frame_vertices->push_back(pose(motion.WorldFromJoint(f)));
}

}  // namespace mvcap
