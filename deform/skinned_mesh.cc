#include "deform/skinned_mesh.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace mvcap {
namespace {

constexpr double kWeightSumTolerance = 1e-9;      // for in-memory contracts
constexpr double kFileWeightSumTolerance = 1e-6;  // for files (may come from other tools)

}  // namespace

void SkinnedMesh::Check() const {
  skeleton.Check();
  const int n = num_vertices();
  const int nj = skeleton.num_joints();
  if (static_cast<int>(labels.size()) != n)
    throw std::invalid_argument("SkinnedMesh: labels size " + std::to_string(labels.size()) +
                                " != vertex count " + std::to_string(n));
  if (weight_joints.rows() != n || weights.rows() != n)
    throw std::invalid_argument("SkinnedMesh: weight rows differ from vertex count");
  for (int i = 0; i < n; ++i) {
    if (labels[i] < 0 || labels[i] >= nj)
      throw std::invalid_argument("SkinnedMesh: vertex " + std::to_string(i) +
                                  " has label out of range");
    double sum = 0.0;
    int used = 0;
    for (int k = 0; k < kMaxSkinInfluences; ++k) {
      const int j = weight_joints(i, k);
      const double w = weights(i, k);
      if (j < 0) {
        if (w != 0.0)
          throw std::invalid_argument("SkinnedMesh: vertex " + std::to_string(i) +
                                      " has a weight in an unused slot");
        continue;
      }
      if (j >= nj)
        throw std::invalid_argument("SkinnedMesh: vertex " + std::to_string(i) +
                                    " weight names joint " + std::to_string(j) + " out of range");
      if (!(w >= 0.0) || !std::isfinite(w))
        throw std::invalid_argument("SkinnedMesh: vertex " + std::to_string(i) +
                                    " has a negative or non-finite weight");
      sum += w;
      ++used;
    }
    if (used == 0 || std::abs(sum - 1.0) > kWeightSumTolerance)
      throw std::invalid_argument("SkinnedMesh: weights of vertex " + std::to_string(i) +
                                  " sum to " + std::to_string(sum) + ", not 1");
  }
}

Eigen::MatrixX3d SkinVertices(const SkinnedMesh& skinned, const Pose& pose) {
  if (static_cast<int>(pose.local_rotations.size()) != skinned.skeleton.num_joints())
    throw std::invalid_argument("SkinVertices: pose has " +
                                std::to_string(pose.local_rotations.size()) + " joints, skeleton " +
                                std::to_string(skinned.skeleton.num_joints()));
  if (skinned.weight_joints.rows() != skinned.mesh.V.rows() ||
      skinned.weights.rows() != skinned.mesh.V.rows())
    throw std::invalid_argument("SkinVertices: weight rows differ from vertex count");
  const std::vector<Eigen::Isometry3d> transforms = SkinningTransforms(skinned.skeleton, pose);
  const int nj = skinned.skeleton.num_joints();
  Eigen::MatrixX3d out(skinned.mesh.V.rows(), 3);
  for (Eigen::Index i = 0; i < skinned.mesh.V.rows(); ++i) {
    const Eigen::Vector3d x = skinned.mesh.V.row(i).transpose();
    Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
    for (int k = 0; k < kMaxSkinInfluences; ++k) {
      const int j = skinned.weight_joints(i, k);
      if (j < 0) continue;
      if (j >= nj) throw std::invalid_argument("SkinVertices: weight joint out of range");
      displacement += skinned.weights(i, k) * (transforms[j] * x - x);
    }
    out.row(i) = (x + displacement).transpose();
  }
  return out;
}

bool WriteSkinnedMesh(const std::string& ply_path, const std::string& json_path,
                      const SkinnedMesh& skinned, std::string* error) {
  skinned.Check();
  using nlohmann::json;
  const Skeleton& sk = skinned.skeleton;
  const Eigen::MatrixX3d rest = sk.RestPositions();
  json doc;
  doc["format"] = "mvcap-skinned-mesh";
  doc["version"] = 1;
  doc["mesh"] = std::filesystem::path(ply_path).filename().string();
  doc["vertex_count"] = skinned.num_vertices();
  json joints = json::array();
  for (int j = 0; j < sk.num_joints(); ++j) {
    json jj;
    jj["name"] = sk.names[j];
    jj["parent"] = sk.parents[j] < 0 ? json(nullptr) : json(sk.names[sk.parents[j]]);
    jj["rest_offset"] = {sk.rest_offsets[j].x(), sk.rest_offsets[j].y(), sk.rest_offsets[j].z()};
    jj["rest_position"] = {rest(j, 0), rest(j, 1), rest(j, 2)};
    joints.push_back(jj);
  }
  doc["joints"] = joints;
  doc["labels"] = skinned.labels;
  json weights = json::array();
  for (int i = 0; i < skinned.num_vertices(); ++i) {
    json row = json::array();
    for (int k = 0; k < kMaxSkinInfluences; ++k)
      if (skinned.weight_joints(i, k) >= 0)
        row.push_back(json::array({skinned.weight_joints(i, k), skinned.weights(i, k)}));
    weights.push_back(row);
  }
  doc["weights"] = weights;

  // JSON first to a temporary; the PLY is renamed into place by WriteMesh, then the JSON.
  const std::string tmp = TemporaryPathFor(json_path);
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) {
      *error = json_path + ": cannot open for writing";
      return false;
    }
    out << doc.dump() << '\n';
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      *error = json_path + ": write failed";
      return false;
    }
  }
  if (!WriteMesh(ply_path, skinned.mesh, error)) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return false;
  }
  return RenameIntoPlace(tmp, json_path, error);
}

bool ReadSkinnedMesh(const std::string& ply_path, const std::string& json_path,
                     SkinnedMesh* skinned, std::string* error) {
  using nlohmann::json;
  SkinnedMesh out;
  if (!ReadMesh(ply_path, &out.mesh, error)) return false;
  std::ifstream in(json_path, std::ios::binary);
  if (!in) {
    *error = json_path + ": cannot open skinning sidecar";
    return false;
  }
  json doc;
  try {
    doc = json::parse(in);
  } catch (const std::exception& e) {
    *error = json_path + ": not valid JSON: " + e.what();
    return false;
  }
  auto fail = [&](const std::string& what) {
    *error = json_path + ": " + what;
    return false;
  };
  try {
    if (doc.value("format", std::string()) != "mvcap-skinned-mesh")
      return fail("format is not \"mvcap-skinned-mesh\"");
    if (doc.value("version", 0) != 1) return fail("unsupported version");
    const int n = static_cast<int>(out.mesh.V.rows());
    const int n_json = doc.at("vertex_count").get<int>();
    if (n_json != n)
      return fail("vertex count mismatch: sidecar says " + std::to_string(n_json) + ", " +
                  ply_path + " has " + std::to_string(n));
    const json& joints = doc.at("joints");
    if (!joints.is_array() || joints.empty()) return fail("no joints");
    Skeleton& sk = out.skeleton;
    for (const json& jj : joints) {
      const std::string name = jj.at("name").get<std::string>();
      if (sk.Find(name) >= 0) return fail("joint \"" + name + "\" listed twice");
      int parent = -1;
      if (!jj.at("parent").is_null()) {
        const std::string pname = jj.at("parent").get<std::string>();
        parent = sk.Find(pname);
        if (parent < 0)
          return fail("joint \"" + name + "\" has missing parent joint \"" + pname +
                      "\" (parents must precede children)");
      } else if (!sk.names.empty()) {
        return fail("joint \"" + name + "\" is a second root");
      }
      const json& o = jj.at("rest_offset");
      if (!o.is_array() || o.size() != 3) return fail("joint \"" + name + "\": bad rest_offset");
      sk.names.push_back(name);
      sk.parents.push_back(parent);
      sk.rest_offsets.emplace_back(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
    }
    const int nj = sk.num_joints();
    const json& labels = doc.at("labels");
    if (!labels.is_array() || static_cast<int>(labels.size()) != n)
      return fail("labels: " + std::to_string(labels.size()) + " entries for " + std::to_string(n) +
                  " vertices (vertex count mismatch)");
    out.labels.resize(n);
    for (int i = 0; i < n; ++i) {
      const int l = labels[i].get<int>();
      if (l < 0 || l >= nj)
        return fail("vertex " + std::to_string(i) + " label " + std::to_string(l) +
                    " names a missing joint (" + std::to_string(nj) + " joints)");
      out.labels[i] = l;
    }
    const json& weights = doc.at("weights");
    if (!weights.is_array() || static_cast<int>(weights.size()) != n)
      return fail("weights: " + std::to_string(weights.size()) + " rows for " + std::to_string(n) +
                  " vertices (vertex count mismatch)");
    out.weight_joints.setConstant(n, kMaxSkinInfluences, -1);
    out.weights.setZero(n, kMaxSkinInfluences);
    for (int i = 0; i < n; ++i) {
      const json& row = weights[i];
      if (!row.is_array() || row.empty() || row.size() > kMaxSkinInfluences)
        return fail("vertex " + std::to_string(i) + " has " + std::to_string(row.size()) +
                    " weights (need 1 to 4)");
      double sum = 0.0;
      for (size_t k = 0; k < row.size(); ++k) {
        const int j = row[k].at(0).get<int>();
        const double w = row[k].at(1).get<double>();
        if (j < 0 || j >= nj)
          return fail("vertex " + std::to_string(i) + " weight names missing joint " +
                      std::to_string(j) + " (" + std::to_string(nj) + " joints)");
        if (!(w >= 0.0) || !std::isfinite(w))
          return fail("vertex " + std::to_string(i) + " has a negative weight");
        out.weight_joints(i, static_cast<int>(k)) = j;
        out.weights(i, static_cast<int>(k)) = w;
        sum += w;
      }
      if (std::abs(sum - 1.0) > kFileWeightSumTolerance) {
        std::ostringstream msg;
        msg << "weights of vertex " << i << " sum to " << sum << ", not 1";
        return fail(msg.str());
      }
      // Renormalize within the file tolerance so the in-memory contract (1e-9) holds.
      if (std::abs(sum - 1.0) > kWeightSumTolerance) out.weights.row(i) /= sum;
    }
  } catch (const json::exception& e) {
    return fail(std::string("malformed sidecar: ") + e.what());
  }
  *skinned = std::move(out);
  return true;
}

}  // namespace mvcap
