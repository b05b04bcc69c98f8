// Which sanitizer instruments this test binary. GCC says so with __SANITIZE_ADDRESS__ and
// __SANITIZE_THREAD__, clang with __has_feature(address_sanitizer) and
// __has_feature(thread_sanitizer).
#pragma once

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CCGE_TEST_ASAN 1
#endif
#if __has_feature(thread_sanitizer)
#define CCGE_TEST_TSAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) && !defined(CCGE_TEST_ASAN)
#define CCGE_TEST_ASAN 1
#endif
#if defined(__SANITIZE_THREAD__) && !defined(CCGE_TEST_TSAN)
#define CCGE_TEST_TSAN 1
#endif
