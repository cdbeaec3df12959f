#include "deform/internal/streamed_array.h"

#include <sys/mman.h>

#include <algorithm>
#include <new>

namespace mvcap {

void* AllocateStreamed(size_t bytes) {
  constexpr size_t kHugePage = size_t{2} << 20;
  const size_t size = std::max<size_t>(1, (bytes + kHugePage - 1) / kHugePage) * kHugePage;
  void* p = std::aligned_alloc(kHugePage, size);
  if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(p, size, MADV_HUGEPAGE);  // advice only: on failure the pages stay ordinary
#endif
  return p;
}

}  // namespace mvcap
