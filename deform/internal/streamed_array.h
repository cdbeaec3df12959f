#pragma once
/// Arrays that every per-frame solve reads once from end to end (factor values, harmonic bases):
/// allocated on 2 MB boundaries and advised as transparent huge pages, so that the TLB covers the
/// whole array and the hardware prefetcher is not stopped at every 4 KB page boundary. Measured
/// on the 100k-vertex cylinder: 20-25% off a frame.

#include <cstddef>
#include <cstdlib>
#include <memory>
#include <type_traits>

namespace mvcap {

/// Returns at least `bytes` of uninitialized memory aligned to 2 MB, advised with
/// madvise(MADV_HUGEPAGE) (Linux: honoured in the 'always' and 'madvise' THP modes; elsewhere, or
/// when refused, ordinary pages). Release with std::free. Throws std::bad_alloc.
void* AllocateStreamed(size_t bytes);

/// A fixed-size array of trivially copyable T in AllocateStreamed memory (uninitialized).
template <typename T>
class StreamedArray {
  static_assert(std::is_trivially_copyable_v<T>, "StreamedArray holds plain values");

 public:
  StreamedArray() = default;
  explicit StreamedArray(size_t size)
      : data_(static_cast<T*>(AllocateStreamed(size * sizeof(T)))), size_(size) {}

  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  T& operator[](size_t i) { return data_.get()[i]; }
  const T& operator[](size_t i) const { return data_.get()[i]; }

 private:
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  size_t size_ = 0;
};

}  // namespace mvcap
