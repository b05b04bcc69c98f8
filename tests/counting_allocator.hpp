// Counting allocations in the no-allocation tests (counting_allocator.cpp).
#pragma once

// ASan owns malloc; the Release and Debug builds count. GCC says so with
// __SANITIZE_ADDRESS__, clang with __has_feature(address_sanitizer).
#if defined(__SANITIZE_ADDRESS__)
#define CCGE_COUNTING_ALLOCATOR 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CCGE_COUNTING_ALLOCATOR 0
#else
#define CCGE_COUNTING_ALLOCATOR 1
#endif
#else
#define CCGE_COUNTING_ALLOCATOR 1
#endif

namespace ccge::test {

// Counts heap allocations (operator new, malloc, calloc, realloc, aligned allocations) made
// in its lifetime, on any thread. One at a time.
class CountAllocations {
 public:
  CountAllocations();
  ~CountAllocations();
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
  long count() const;
};

}  // namespace ccge::test
