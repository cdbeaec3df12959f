#include "pipeline/stage_plan.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace mvcap {
namespace {

std::vector<ChunkRange> CutIntoChunks(int first, int end, int chunk_frames, int overlap) {
  if (chunk_frames <= 0 || chunk_frames >= end - first) return {ChunkRange{first, end, first, end}};
  std::vector<ChunkRange> chunks;
  for (int s = first; s < end; s += chunk_frames) {
    const int own_end = std::min(end, s + chunk_frames);
    chunks.push_back(ChunkRange{s, std::min(end, own_end + overlap), s, own_end});
  }
  return chunks;
}

std::string ChunkSuffix(int part) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "%03d", part);
  return buffer;
}

}  // namespace

std::string PipelineStageOf(const std::string& planned_stage) {
  if (planned_stage == kAnimatePrecomputeStage) return "animate";
  if (planned_stage == kTextureCorrectionStage) return "texture";
  return planned_stage;
}

std::vector<int> StagePlan::Parts() const {
  std::vector<int> parts;
  for (int c = 0; c < static_cast<int>(chunks.size()); ++c) parts.push_back(c);
  if (chunked()) parts.push_back(kMergePart);
  return parts;
}

std::vector<int> StagePlan::PartDependencies(int part) const {
  if (part == kMergePart) {
    std::vector<int> all;
    for (int c = 0; c < static_cast<int>(chunks.size()); ++c) all.push_back(c);
    return all;
  }
  if (part == 1 && chained_chunks) return {0};
  if (part > 1 && chained_chunks) return {0, part - 1};
  return {};
}

bool TakeFrameRange(const TakeSpec& take, int* first, int* end, std::string* error) {
  const fs::path take_json = fs::path(take.Input("take")) / "take.json";
  std::ifstream in(take_json);
  if (!in) {
    *error = take_json.string() + ": cannot read";
    return false;
  }
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("frame_count") || !j["frame_count"].is_number_integer()) {
    *error = take_json.string() + ": not a take.json (no integer frame_count)";
    return false;
  }
  const int count = j["frame_count"].get<int>();
  *first = take.first_frame;
  *end = take.frames > 0 ? std::min(count, take.first_frame + take.frames) : count;
  if (*end <= *first) {
    *error = take.name + ": first_frame " + std::to_string(take.first_frame) +
             " is past the take's " + std::to_string(count) + " frames";
    return false;
  }
  return true;
}

bool PlanTake(const TakeSpec& take, std::vector<StagePlan>* plans, std::string* error) {
  plans->clear();
  int first = 0, end = 0;
  if (!TakeFrameRange(take, &first, &end, error)) return false;
  for (const StageSpec& spec : take.stages) {
    StagePlan plan;
    plan.stage = spec.name;
    if (spec.name == "track") {
      plan.chunks = CutIntoChunks(first, end, spec.chunk_frames, spec.overlap_frames);
      plan.chained_chunks = plan.chunked();
      plan.adapted_template = plan.chunked() && !spec.Has("no-adapt-shape");
    } else if (spec.name == "animate") {
      plan.chunks = CutIntoChunks(first, end, spec.chunk_frames, 0);
      plan.upstream = {"track"};
      if (plan.chunked()) {
        StagePlan precompute;
        precompute.stage = kAnimatePrecomputeStage;
        precompute.chunks = {
            plan.chunks.front()};  // the frames of chunk 0 (the basis is the scan's)
        precompute.upstream = {"track"};
        plans->push_back(precompute);
        plan.upstream.push_back(kAnimatePrecomputeStage);
      }
    } else {
      plan.chunks = CutIntoChunks(first, end, spec.chunk_frames, 0);
      plan.upstream = {"track"};
      if (plan.chunked()) {
        StagePlan correction;
        correction.stage = kTextureCorrectionStage;
        correction.chunks = {ChunkRange{first, end, first, end}};
        correction.upstream = {"track"};
        plans->push_back(correction);
        plan.upstream.push_back(kTextureCorrectionStage);
      }
    }
    plans->push_back(plan);
  }
  return true;
}

std::string PartName(const std::string& stage, int part) {
  if (part == kMergePart) return stage + ".merge";
  return stage + ".chunk" + ChunkSuffix(part);
}

std::string StageOutputDir(const TakeSpec& take, const std::string& stage) {
  return (fs::path(take.out_dir) / stage).string();
}

std::string PartOutputDir(const TakeSpec& take, const StagePlan& plan, int part) {
  if (!plan.chunked() || part == kMergePart) return StageOutputDir(take, plan.stage);
  return (fs::path(take.out_dir) / "chunks" / plan.stage / ChunkSuffix(part)).string();
}

std::string PartManifestPath(const TakeSpec& take, const StagePlan& plan, int part) {
  const std::string name =
      !plan.chunked() || part == kMergePart ? plan.stage : PartName(plan.stage, part);
  return (fs::path(take.out_dir) / "manifests" / (name + ".json")).string();
}

std::string PartLogPath(const TakeSpec& take, const StagePlan& plan, int part) {
  const std::string name = !plan.chunked() ? plan.stage : PartName(plan.stage, part);
  return (fs::path(take.out_dir) / "logs" / (name + ".log")).string();
}

}  // namespace mvcap
