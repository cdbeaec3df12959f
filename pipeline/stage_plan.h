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
/// OUT/<stage>/. Track chunks each start with the tracker's own initialization and run
/// `overlap_frames` past their end; the merge blends the overlap linearly. Unless the track
/// options hold `no-adapt-shape`, chunks 1..n-1 wait for chunk 0 and track with the template it
/// adapted to the performer (`--no-adapt-shape`), so every chunk fits the same body.

#include <string>
#include <vector>

#include "pipeline/pipeline_spec.h"

namespace mvcap {

/// The part index of a chunked stage's merge.
constexpr int kMergePart = -1;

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
  /// Track: chunks 1..n-1 use chunk 0's adapted template and wait for it.
  bool later_chunks_wait_for_first = false;
  /// Stages whose outputs this stage reads (done before any of its parts start).
  std::vector<std::string> upstream;

  bool chunked() const { return chunks.size() > 1; }
  /// Its parts in an order that respects their dependencies: 0..n-1, then kMergePart if chunked.
  std::vector<int> Parts() const;
  /// The parts of this stage that `part` waits for (chunk 0 for a later track chunk; every chunk
  /// for the merge).
  std::vector<int> PartDependencies(int part) const;
};

/// The frames a take's stages process: [first_frame, first_frame + frames) clipped to the take's
/// frame count (take.json). False with `error` when take.json cannot be read or the range is empty.
bool TakeFrameRange(const TakeSpec& take, int* first, int* end, std::string* error);

/// Every stage of the take, in order, with its chunks. False with `error` as TakeFrameRange, or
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
