#pragma once
/// Merging the chunks of a stage into one output folder, as if one task had processed every
/// frame.
///
/// Track: frame f owned by chunk k is taken from chunk k, except in the overlap at the start of
/// chunk k > 0 (the frames chunk k-1 also tracked, f in [own_first_k, end_{k-1})), where the
/// template meshes and joints are blended linearly, w_k = (f - own_first_k + 1) / (overlap + 1)
/// and w_{k-1} = 1 - w_k (chained chunks agree there but for their backward passes, which each
/// judge their own frames); motion.bvh takes each
/// frame from the chunk of larger weight (BVH rotations do not blend linearly). Frames outside
/// an overlap are copied byte for byte. report.json: per-frame arrays from the owning chunk,
/// counters summed, each chunk's report under "chunks". template_adapted.* comes from chunk 0.
/// Overlay videos (when every chunk wrote them) are joined as the BVH is: each frame from the
/// chunk of larger weight, re-encoded losslessly (FFV1).
///
/// Animate: each chunk's NNNNNN.ply are copied byte for byte; report.json as for track.

#include <string>
#include <vector>

#include "pipeline/stage_plan.h"

namespace mvcap {

/// Merges track chunk folders (`chunk_dirs[k]` processed `chunks[k]`) into `out_dir` (created).
/// False with `error` naming the chunk file that is missing or malformed.
bool MergeTrackChunks(const std::vector<std::string>& chunk_dirs, const std::vector<ChunkRange>& chunks,
                      const std::string& out_dir, std::string* error);

/// Merges animate chunk folders (PLY frames) into `out_dir`. False with `error` as above.
bool MergeAnimateChunks(const std::vector<std::string>& chunk_dirs, const std::vector<ChunkRange>& chunks,
                        const std::string& out_dir, std::string* error);

/// The weight of chunk k in frame f of a merged track (1 outside overlaps, see the file comment);
/// chunk k-1 has 1 - weight.
double ChunkBlendWeight(const std::vector<ChunkRange>& chunks, int k, int frame);

}  // namespace mvcap
