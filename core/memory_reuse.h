#pragma once
/// Heap settings for a process that allocates and frees the same large buffers every frame.
///
/// glibc's malloc gives memory back to the kernel as soon as enough of it is free at the top of
/// a heap (the trim threshold) and serves large blocks by fresh mappings (the mmap threshold).
/// Both adapt to the program only until either is set. A tracker's per-frame images (640x480
/// floats are 1.2 MB, and a frame of 8 cameras makes hundreds of such temporaries) are then
/// returned and faulted in again every frame: on the Blender-rendered walk take, 12.6% of the
/// silhouette stage's time was the kernel's page-fault handler.

namespace mvcap {

/// Keeps freed memory in the process for reuse: blocks under 32 MiB come from the heap, and a
/// heap is trimmed only when more than 512 MiB at its top are free (glibc; elsewhere nothing
/// happens). Results are unchanged; the peak resident size can stay at its high-water mark.
/// Call once, at the start of main(), before any thread starts.
void KeepFreedMemoryForReuse();

}  // namespace mvcap
