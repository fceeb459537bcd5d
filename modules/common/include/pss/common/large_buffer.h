#pragma once
/** \file large_buffer.h
 *  \brief An allocator for the large per-sample scratch arrays of the batch algorithms.
 *
 *  A fresh array costs a page fault per 4 KiB on its first write: the kernel must hand out
 *  zeroed pages one at a time, under a lock that all threads of the process share. For the
 *  arrays of a whole-cloud pass (neighbour lists, flags, sorted copies: tens of MiB) that is
 *  a large part of the run time, and it does not get faster with more threads. This
 *  allocator maps arrays of 1 MiB and more directly and, on Linux, asks for transparent huge
 *  pages (madvise MADV_HUGEPAGE: one fault per 2 MiB where the kernel allows it, in both the
 *  "always" and the "madvise" THP settings). Smaller arrays, and other systems, use
 *  operator new (and so does every array under AddressSanitizer). Contents are value-initialised by the containers as usual. */
#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

// Under AddressSanitizer every array goes through operator new, which it guards.
#if defined(__SANITIZE_ADDRESS__)
#define PSS_LARGE_BUFFER_MMAP 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PSS_LARGE_BUFFER_MMAP 0
#endif
#endif
#if !defined(PSS_LARGE_BUFFER_MMAP) && defined(__linux__) && defined(MADV_HUGEPAGE)
#define PSS_LARGE_BUFFER_MMAP 1
#elif !defined(PSS_LARGE_BUFFER_MMAP)
#define PSS_LARGE_BUFFER_MMAP 0
#endif

namespace pss {

template <typename T>
class LargeBufferAllocator {
public:
  using value_type = T;
  LargeBufferAllocator() noexcept = default;
  template <typename U>
  LargeBufferAllocator(const LargeBufferAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
#if PSS_LARGE_BUFFER_MMAP
    if (bytes >= kMapped) {
      // Over-map by one huge page, then trim to a 2 MiB aligned range (huge pages need it).
      const std::size_t size = rounded(bytes);
      void* raw = mmap(nullptr, size + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (raw == MAP_FAILED) throw std::bad_alloc();
      char* base = static_cast<char*>(raw);
      char* aligned = base + (kHuge - reinterpret_cast<std::uintptr_t>(base) % kHuge) % kHuge;
      if (aligned > base) munmap(base, static_cast<std::size_t>(aligned - base));
      const std::size_t tail = static_cast<std::size_t>(base + size + kHuge - (aligned + size));
      if (tail > 0) munmap(aligned + size, tail);
      madvise(aligned, size, MADV_HUGEPAGE);  // a hint: ignored where THP is off
      return reinterpret_cast<T*>(aligned);
    }
#endif
    return static_cast<T*>(::operator new(bytes));
  }
  void deallocate(T* p, std::size_t n) noexcept {
#if PSS_LARGE_BUFFER_MMAP
    if (n * sizeof(T) >= kMapped) {
      munmap(p, rounded(n * sizeof(T)));
      return;
    }
#endif
    ::operator delete(p);
  }
  template <typename U>
  bool operator==(const LargeBufferAllocator<U>&) const noexcept {
    return true;
  }
  template <typename U>
  bool operator!=(const LargeBufferAllocator<U>&) const noexcept {
    return false;
  }

private:
  static constexpr std::size_t kMapped = std::size_t(1) << 20;  // 1 MiB
  static constexpr std::size_t kHuge = std::size_t(2) << 20;    // 2 MiB pages
  static std::size_t rounded(std::size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }
};

/** \brief std::vector over LargeBufferAllocator. */
template <typename T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

}  // namespace pss
