#pragma once
/// Heap settings for a process that allocates and frees the same large buffers every frame.
///
/// glibc's malloc gives memory back to the kernel as soon as enough of it is free at the top of
/// a heap (the trim threshold) and serves large blocks by fresh mappings (the mmap threshold).
/// With the defaults, a tracker's per-frame images (a 640x480 float image is 1.2 MB, and every
/// camera's frame makes many such temporaries) were returned and faulted in again every frame:
/// on the Blender-rendered walk take, 12.6% of the silhouette stage's time was the kernel's
/// page-fault handler.

namespace mvcap {

/// Keeps freed memory in the process for reuse: blocks under 32 MiB come from the heap, and a
/// heap is trimmed only when more than 512 MiB at its top are free (glibc; elsewhere nothing
/// happens). Results are unchanged; the peak resident size can stay at its high-water mark.
/// Call once, at the start of main(), before any thread starts.
void KeepFreedMemoryForReuse();

}  // namespace mvcap
