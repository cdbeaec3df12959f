#pragma once
/// Merging the chunks of a stage into one output folder, as if one task had processed every
/// frame.
///
/// Track: every frame comes from the chunk that owns it (f in [own_first_k, own_end_k)), copied
/// byte for byte: template meshes, joints.csv rows, motion.bvh lines and overlay frames (the
/// overlay videos, when every chunk wrote them, re-encoded losslessly, FFV1). Chained chunks
/// track the frames they share alike, and of the two the owner saw more of the frames after
/// them, which its backward pass re-tracks from (the chunk before ran `overlap_frames` past its
/// own range for the same reason). report.json: per-frame arrays from the owning chunk,
/// counters summed, each chunk's report under "chunks". template_adapted.* comes from chunk 0.
///
/// Animate: each chunk's NNNNNN.ply are copied byte for byte; report.json as for track.

#include <string>
#include <vector>

#include "pipeline/stage_plan.h"

namespace mvcap {

/// Merges track chunk folders (`chunk_dirs[k]` processed `chunks[k]`) into `out_dir` (created).
/// False with `error` naming the chunk file that is missing or malformed.
bool MergeTrackChunks(const std::vector<std::string>& chunk_dirs,
                      const std::vector<ChunkRange>& chunks, const std::string& out_dir,
                      std::string* error);

/// Merges animate chunk folders (PLY frames) into `out_dir`. False with `error` as above.
bool MergeAnimateChunks(const std::vector<std::string>& chunk_dirs,
                        const std::vector<ChunkRange>& chunks, const std::string& out_dir,
                        std::string* error);

}  // namespace mvcap
