// Vectors whose data starts on a cache line. When two threads write different column
// ranges of the same rows (a GEMM split by output panels of 16 floats = 64 bytes), rows
// that start on a cache line give each thread whole lines of its own: no line ping-pongs
// between the cores while they store partial sums.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace convmotion {

template <typename T>
struct CacheLineAllocator {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  CacheLineAllocator() = default;
  template <typename U>
  CacheLineAllocator(const CacheLineAllocator<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) { ::operator delete(p, kAlign); }
  template <typename U>
  bool operator==(const CacheLineAllocator<U>&) const {
    return true;
  }
  template <typename U>
  bool operator!=(const CacheLineAllocator<U>&) const {
    return false;
  }
};

using AlignedFloats = std::vector<float, CacheLineAllocator<float>>;

}  // namespace convmotion
