// Counting allocations in the no-allocation tests (counting_allocator.cpp).
#pragma once

#include "sanitizers.hpp"

#if defined(CCGE_TEST_ASAN)
#define CCGE_COUNTING_ALLOCATOR 0  // ASan owns malloc; the Release and Debug builds count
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
