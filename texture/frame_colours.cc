#include "texture/frame_colours.h"

#include <algorithm>
#include <stdexcept>

#include "core/parallel_for.h"

namespace mvcap {

const char* ColourMethodName(ColourMethod method) {
  return method == ColourMethod::kBlend ? "blend" : "select";
}

bool ParseColourMethod(const std::string& name, ColourMethod* method) {
  if (name == "blend")
    *method = ColourMethod::kBlend;
  else if (name == "select")
    *method = ColourMethod::kViewSelection;
  else
    return false;
  return true;
}

void FrameColourOptions::Check() const {
  weights.Check();
  selection.Check();
  if (threads < 1) throw std::invalid_argument("FrameColourOptions: threads < 1");
}

void ColourFrame(const TexelMap& map, const Eigen::MatrixX3i& F, const Eigen::MatrixX3i& neighbours,
                 const std::vector<CameraView>& views, const FrameColourOptions& options,
                 FrameColours* out) {
  options.Check();
  const int n = map.size();
  // Every texel is written below, so a reused `out` is only resized.
  out->bgr.resize(n);
  out->weight.resize(n);
  out->seen.resize(n);
  Eigen::VectorXi selected;
  if (options.method == ColourMethod::kViewSelection)
    selected = SelectViews(views, F, neighbours, options.weights, options.selection);
  const int nc = views.size();
  ParallelForBlocks(n, options.threads, [&](int begin, int end) {
    // Texels come face by face: the current face's corners in the chosen view and in every view
    // that may see it are gathered once per face.
    std::vector<int> candidates;
    std::vector<FaceInView> corners(nc);
    FaceInView chosen_corners;
    int face = -1;
    for (int i = begin; i < end; ++i) {
      const int f = map.face[i];
      const int chosen = selected.size() > 0 ? selected[f] : -1;
      if (f != face) {
        face = f;
        candidates.clear();
        for (int v = 0; v < nc; ++v)
          if (FaceMayBeSeen(views[v], F, f, options.weights)) {
            candidates.push_back(v);
            GatherFace(views[v], F, f, &corners[v]);
          }
        if (chosen >= 0) GatherFace(views[chosen], F, f, &chosen_corners);
      }
      float w;
      Eigen::Vector3f c;
      if (chosen >= 0 && SampleFace(views[chosen], chosen_corners, map.b1[i], map.b2[i],
                                    options.weights, &w, &c) == Sight::kSeen) {
        out->bgr[i] = c;
        out->weight[i] = w;
        out->seen[i] = 1;
        continue;
      }
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      float wsum = 0;
      bool seen = false;
      for (int v : candidates) {
        const Sight s =
            SampleFace(views[v], corners[v], map.b1[i], map.b2[i], options.weights, &w, &c);
        if (s == Sight::kHidden) continue;
        seen = true;
        if (s != Sight::kSeen) continue;
        sum += w * c;
        wsum += w;
      }
      out->seen[i] = seen;
      out->weight[i] = wsum;
      out->bgr[i] = wsum > 0 ? Eigen::Vector3f(sum / wsum) : Eigen::Vector3f::Zero();
    }
  });
}

void CollectCorrespondences(const TexelMap& map, const Eigen::MatrixX3i& F,
                            const std::vector<CameraView>& views, const ViewWeightOptions& weights,
                            int stride, std::vector<Correspondence>* points) {
  if (stride < 1) throw std::invalid_argument("CollectCorrespondences: stride < 1");
  for (int i = 0; i < map.num_interior; i += stride) {
    Correspondence p;
    for (size_t v = 0; v < views.size(); ++v) {
      float w;
      Eigen::Vector3f c;
      if (SampleView(views[v], F, map.face[i], map.b1[i], map.b2[i], weights, &w, &c) !=
          Sight::kSeen)
        continue;
      // Corrections are estimated on the raw pixels: undo the view's current correction.
      const ColourCorrection& k = views[v].correction;
      p.camera.push_back(v);
      p.bgr.push_back((c - k.offset).cwiseQuotient(k.gain));
      p.weight.push_back(w);
    }
    if (p.camera.size() >= 2) points->push_back(std::move(p));
  }
}

}  // namespace mvcap
