#pragma once
/// How one take's stages are cut into parts (the unit a worker or a cluster task runs), which
/// parts wait for which, and the folders they write:
///
///     OUT/<stage>/                       the stage's outputs (what the next stage reads)
///     OUT/manifests/<stage>.json         written last: the stage is done
///     OUT/chunks/<stage>/NNN/            a chunk's outputs, when the stage is cut into chunks
///     OUT/manifests/<stage>.chunkNNN.json
///     OUT/logs/<stage>[.chunkNNN|.merge].log
///     OUT/.staging/                      outputs being written (never read as done)
///
/// A stage of one chunk is one part that writes OUT/<stage>/ itself. A stage of n > 1 chunks has
/// parts 0..n-1 (the chunks) and the merge part (kMergePart), which blends the chunks into
/// OUT/<stage>/. Track chunks are chained: chunk k > 0 waits for chunk k-1 and continues its
/// track from the tracker state chunk k-1 had after its last owned frame (`--continue-from`,
/// `--save-state-after`), so it tracks as one run over the whole range would, instead of
/// initializing afresh (a fresh initialization settled 5-11 mm away, and once on a flipped arm,
/// on the fixture). Each chunk runs `overlap_frames` past its end, so its backward pass sees
/// the frames after its range; the merge takes each frame from the chunk that owns it. Unless the
/// track options hold `no-adapt-shape`, chunk 0 adapts the template to the performer and
/// chunks 1..n-1 track with its template_adapted.json (`--no-adapt-shape`), so every chunk fits the
/// same body.
///
/// An animate of n > 1 chunks is preceded by the stage kAnimatePrecomputeStage of one part,
/// which writes OUT/animate-precompute/precompute.bin (pipeline/stored_precompute.h, `mvcap
/// animate --precompute-only`); every animate chunk reads it (`--load-precompute`) instead of
/// solving the harmonic system again, and is redone when it changes (it is their upstream).
///
/// A texture of n > 1 chunks is a map-reduce (texture/fusion_chunk.h): kTextureCorrectionStage
/// estimates the colour correction once (OUT/texture-correction/corrections.json, over frames
/// spread over the whole take as one run does); each chunk colours its frames with it into
/// colours.bin (`mvcap texture --colour-frames`); the merge runs `mvcap texture --fuse` over the
/// chunks' folders, which fuses and writes what one run writes.

#include <string>
#include <vector>

#include "pipeline/pipeline_spec.h"

namespace mvcap {

/// The part index of a chunked stage's merge.
constexpr int kMergePart = -1;

/// The stage that stores a chunked animate's precompute, and its file in the stage's folder.
constexpr const char* kAnimatePrecomputeStage = "animate-precompute";
constexpr const char* kStoredPrecomputeFile = "precompute.bin";
/// The stage that estimates a chunked texture's colour correction, and its file.
constexpr const char* kTextureCorrectionStage = "texture-correction";
constexpr const char* kCorrectionsFile = "corrections.json";

/// The pipeline stage a planned stage belongs to: "animate" for kAnimatePrecomputeStage,
/// "texture" for kTextureCorrectionStage, else
/// the stage itself (its options, inputs and --stages selection are that stage's).
std::string PipelineStageOf(const std::string& planned_stage);

/// Frames of one chunk: it processes [first, end) and owns [own_first, own_end) of the merged
/// output (end > own_end by the overlap for all but the last track chunk).
struct ChunkRange {
  int first = 0, end = 0;
  int own_first = 0, own_end = 0;
};

/// One stage of a take, cut into parts.
struct StagePlan {
  std::string stage;
  std::vector<ChunkRange> chunks;  ///< at least one
  /// Track: chunk k > 0 continues chunk k-1's track (waits for it and for chunk 0, whose
  /// adapted template it uses when `adapted_template`).
  bool chained_chunks = false;
  bool adapted_template = false;
  /// Stages whose outputs this stage reads (done before any of its parts start).
  std::vector<std::string> upstream;

  bool chunked() const { return chunks.size() > 1; }
  /// Its parts in an order that respects their dependencies: 0..n-1, then kMergePart if chunked.
  std::vector<int> Parts() const;
  /// The parts of this stage that `part` waits for (chunks 0 and k-1 for a chained chunk k;
  /// every chunk for the merge).
  std::vector<int> PartDependencies(int part) const;
};

/// The frames a take's stages process: [first_frame, first_frame + frames) clipped to the take's
/// frame count (take.json). False with `error` when take.json cannot be read or the range is empty.
bool TakeFrameRange(const TakeSpec& take, int* first, int* end, std::string* error);

/// Every stage of the take, in order, with its chunks (and kAnimatePrecomputeStage before a
/// chunked animate). False with `error` as TakeFrameRange, or
/// when a stage's upstream stage is not in the take's stages and has no manifest yet is fine:
/// upstream stages are checked when a part starts.
bool PlanTake(const TakeSpec& take, std::vector<StagePlan>* plans, std::string* error);

/// "track", "track.chunk002", "track.merge": the part's name in logs, manifests and status.
std::string PartName(const std::string& stage, int part);

/// Folders and files of a part (see the file comment).
std::string StageOutputDir(const TakeSpec& take, const std::string& stage);
std::string PartOutputDir(const TakeSpec& take, const StagePlan& plan, int part);
std::string PartManifestPath(const TakeSpec& take, const StagePlan& plan, int part);
std::string PartLogPath(const TakeSpec& take, const StagePlan& plan, int part);

}  // namespace mvcap
