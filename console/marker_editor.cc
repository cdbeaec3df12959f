#include "console/marker_editor.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <stdexcept>

#include "core/clock.h"
#include "deform/alignment.h"
#include "deform/mesh_io.h"
#include "deform/skinned_mesh.h"

namespace mvcap {
namespace fs = std::filesystem;

namespace {

double MsSince(std::chrono::steady_clock::time_point t) { return 1e3 * Seconds(t); }

bool LoadSequence(const std::string& dir, std::vector<int>* frames,
                  std::vector<Eigen::MatrixX3d>* V, Eigen::MatrixX3i* F, std::string* error) {
  std::map<int, std::string> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, std::regex(R"(\d{6}\.ply)")))
      files[std::stoi(name.substr(0, 6))] = e.path().string();
  }
  if (files.empty()) {
    if (error) *error = dir + ": no NNNNNN.ply template frames";
    return false;
  }
  for (const auto& [f, path] : files) {
    TriMesh mesh;
    if (!ReadMesh(path, &mesh, error)) return false;
    frames->push_back(f);
    V->push_back(mesh.V);
    *F = mesh.F;
  }
  return true;
}

}  // namespace

std::unique_ptr<MarkerEditor> MarkerEditor::Open(const MarkerEditorInputs& inputs,
                                                 std::string* error) {
  std::unique_ptr<MarkerEditor> e(new MarkerEditor());
  e->inputs_ = inputs;
  TriMesh scan;
  if (!ReadMesh(inputs.scan, &scan, error)) return nullptr;
  e->scan_V_ = scan.V;
  e->scan_F_ = scan.F;
  std::ifstream in(inputs.template_skin);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) {
    if (error) *error = inputs.template_skin + ": not valid JSON";
    return nullptr;
  }
  const std::string ply =
      (fs::path(inputs.template_skin).parent_path() / j.value("mesh", "")).string();
  SkinnedMesh skinned;
  if (!ReadSkinnedMesh(ply, inputs.template_skin, &skinned, error)) return nullptr;
  if (!LoadSequence(inputs.template_seq, &e->source_frames_, &e->template_frames_, &e->template_F_,
                    error))
    return nullptr;
  if (e->template_frames_[0].rows() != skinned.mesh.V.rows()) {
    if (error) *error = inputs.template_seq + ": another vertex count than " + inputs.template_skin;
    return nullptr;
  }
  // The template into the scan's frame, as mvcap animate does.
  Similarity3d template_from_scan;
  PcaAlignmentSummary summary;
  if (!PcaAlign(e->scan_V_, skinned.mesh.V, {}, &template_from_scan, &summary, error))
    return nullptr;
  const Similarity3d scan_from_template = template_from_scan.Inverse();
  e->template_rest_ = scan_from_template.Apply(skinned.mesh.V);
  for (auto& f : e->template_frames_) f = scan_from_template.Apply(f);
  std::vector<MarkerPair> markers;
  if (!inputs.markers.empty()) {
    if (!ReadMarkers(inputs.markers, &markers, error)) return nullptr;
  } else {
    const Eigen::MatrixX3d joints = scan_from_template.Apply(skinned.skeleton.RestPositions());
    const std::vector<int> tv =
        DefaultTemplateMarkers(e->template_rest_, skinned.labels, joints, skinned.skeleton.parents);
    Eigen::MatrixX3d P(tv.size(), 3);
    for (size_t k = 0; k < tv.size(); ++k) P.row(k) = e->template_rest_.row(tv[k]);
    const std::vector<int> sv = ProposeScanPartners(P, e->scan_V_);
    for (size_t k = 0; k < tv.size(); ++k) markers.push_back({tv[k], sv[k], 1.0});
  }
  if (!e->Rebuild(markers, error)) return nullptr;
  return e;
}

bool MarkerEditor::Rebuild(const std::vector<MarkerPair>& markers, std::string* error) {
  const auto start = std::chrono::steady_clock::now();
  if (!ValidateMarkers(markers, static_cast<int>(template_rest_.rows()),
                       static_cast<int>(scan_V_.rows()), error))
    return false;
  const int K = static_cast<int>(markers.size());
  std::vector<int> scan_markers;
  Eigen::VectorXd weights(K);
  Eigen::MatrixX3d reference(K, 3);
  for (int k = 0; k < K; ++k) {
    scan_markers.push_back(markers[k].scan_vertex);
    weights[k] = markers[k].weight;
    reference.row(k) = template_rest_.row(markers[k].template_vertex);
  }
  // A low-rank edit of the current deformation when it has one; a full precompute (the new
  // base of later edits) when the edit is refused (too many changes since the last precompute,
  // or a set the deformation rejects, which the precompute then names).
  const std::vector<MarkerPair> previous = markers_;
  GuidedDeformation::MarkerEditSummary es;
  std::string edit_error;
  const bool edited = low_rank_edits_ && deformation_.num_vertices() > 0 &&
                      deformation_.EditMarkers(scan_markers, weights, reference, &es, &edit_error);
  GuidedDeformation previous_deformation;
  GuidedDeformation::PrecomputeSummary ps;
  if (!edited) {
    GuidedDeformation deformation;
    GuidedDeformation::Options options;
    options.editable = true;
    try {
      if (!deformation.Precompute(scan_V_, scan_F_, scan_markers, weights, reference, options, &ps,
                                  error))
        return false;
    } catch (const std::invalid_argument& e) {
      if (error) *error = e.what();
      return false;
    }
    previous_deformation = std::move(deformation_);
    deformation_ = std::move(deformation);
  }
  markers_ = markers;
  const auto solve_start = std::chrono::steady_clock::now();
  if (!SolveCurrent(error)) {
    RestoreMarkers(previous, edited, std::move(previous_deformation));
    return false;
  }
  last_edit_ = {{"mode", edited ? "low-rank" : "precompute"},
                {"changed_vertices", edited ? es.changed_vertices : K},
                {"edit_s", edited ? es.total_s : ps.total_s},
                {"precompute_s", ps.total_s},
                {"laplacian_s", ps.laplacian_s},
                {"factor_s", ps.factor_s},
                {"harmonic_s", edited ? es.harmonic_s : ps.harmonic_s},
                {"solve_ms", MsSince(solve_start)},
                {"total_ms", MsSince(start)},
                {"vertices", scan_V_.rows()},
                {"markers", K}};
  return true;
}

void MarkerEditor::RestoreMarkers(const std::vector<MarkerPair>& previous, bool edited,
                                  GuidedDeformation previous_deformation) {
  markers_ = previous;
  if (!edited) {
    deformation_ = std::move(previous_deformation);
    return;
  }
  // The edit is undone by the inverse edit (back towards the same base: no precompute).
  std::vector<int> scan_markers;
  Eigen::VectorXd weights(static_cast<Eigen::Index>(previous.size()));
  Eigen::MatrixX3d reference(static_cast<Eigen::Index>(previous.size()), 3);
  for (size_t k = 0; k < previous.size(); ++k) {
    scan_markers.push_back(previous[k].scan_vertex);
    weights[static_cast<Eigen::Index>(k)] = previous[k].weight;
    reference.row(static_cast<Eigen::Index>(k)) = template_rest_.row(previous[k].template_vertex);
  }
  std::string error;
  if (!deformation_.EditMarkers(scan_markers, weights, reference, nullptr, &error))
    throw std::logic_error("MarkerEditor: cannot restore the previous marker set: " + error);
}

bool MarkerEditor::SolveCurrent(std::string* error) {
  const int K = static_cast<int>(markers_.size());
  Eigen::MatrixX3d T(K, 3);
  for (int k = 0; k < K; ++k) T.row(k) = template_frames_[frame_].row(markers_[k].template_vertex);
  deformation_.Reset();
  GuidedDeformation::FrameSummary summary;
  Eigen::MatrixX3d V;
  if (!deformation_.Solve(T, &V, &summary, error)) return false;
  deformed_ = V;
  return true;
}

nlohmann::json MarkerEditor::State() const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json markers = nlohmann::json::array();
  for (const MarkerPair& m : markers_)
    markers.push_back(
        {{"template", m.template_vertex}, {"scan", m.scan_vertex}, {"weight", m.weight}});
  return {{"markers", markers},
          {"frames", source_frames_},
          {"frame", frame_},
          {"last_edit", last_edit_},
          {"saved", saved_}};
}

bool MarkerEditor::Add(int template_vertex, int scan_vertex, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (template_vertex < 0 || template_vertex >= template_rest_.rows()) {
    if (error) *error = "template vertex " + std::to_string(template_vertex) + " out of range";
    return false;
  }
  if (scan_vertex < 0) {
    // The closest scan vertex not yet a marker's partner.
    std::vector<bool> taken(scan_V_.rows(), false);
    for (const MarkerPair& m : markers_) taken[m.scan_vertex] = true;
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < scan_V_.rows(); ++v) {
      const double d = (scan_V_.row(v) - template_rest_.row(template_vertex)).squaredNorm();
      if (!taken[v] && d < best) best = d, scan_vertex = static_cast<int>(v);
    }
  }
  std::vector<MarkerPair> markers = markers_;
  markers.push_back({template_vertex, scan_vertex, 1.0});
  return Rebuild(markers, error);
}

bool MarkerEditor::Move(int marker, int template_vertex, int scan_vertex, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (marker < 0 || marker >= static_cast<int>(markers_.size())) {
    if (error) *error = "marker " + std::to_string(marker) + " out of range";
    return false;
  }
  std::vector<MarkerPair> markers = markers_;
  if (template_vertex >= 0) markers[marker].template_vertex = template_vertex;
  if (scan_vertex >= 0) markers[marker].scan_vertex = scan_vertex;
  return Rebuild(markers, error);
}

bool MarkerEditor::Delete(int marker, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (marker < 0 || marker >= static_cast<int>(markers_.size())) {
    if (error) *error = "marker " + std::to_string(marker) + " out of range";
    return false;
  }
  std::vector<MarkerPair> markers = markers_;
  markers.erase(markers.begin() + marker);
  return Rebuild(markers, error);
}

bool MarkerEditor::SetFrame(int index, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (index < 0 || index >= static_cast<int>(template_frames_.size())) {
    if (error) *error = "frame position " + std::to_string(index) + " out of range";
    return false;
  }
  const int previous = frame_;
  frame_ = index;
  if (!SolveCurrent(error)) {
    frame_ = previous;
    return false;
  }
  return true;
}

bool MarkerEditor::Save(std::string* path, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!WriteMarkers(inputs_.save_path, markers_, error)) return false;
  saved_ = inputs_.save_path;
  if (path) *path = saved_;
  return true;
}

void MarkerEditor::Mesh(int which, Eigen::MatrixX3d* V, Eigen::MatrixX3i* F) const {
  std::lock_guard<std::mutex> lock(mutex_);
  switch (which) {
    case 0:
      *V = template_rest_;
      *F = template_F_;
      break;
    case 1:
      *V = scan_V_;
      *F = scan_F_;
      break;
    case 2:
      *V = deformed_;
      *F = scan_F_;
      break;
    default:
      *V = template_frames_[frame_];
      *F = template_F_;
      break;
  }
}

}  // namespace mvcap
