// The compile-time sizes of `ccge train`: the (hidden, batch) pairs it supports and the replay
// capacity. Hidden width and batch are template arguments of the learner, so every pair is a
// separate instantiation (compile time and binary size grow with the list); this list is the
// one place that names them. To support another pair, add it to SupportedSizes.
#pragma once

#include <string>

namespace ccge::host::train {

template <int H, int B>
struct NetSizes {
  static constexpr int kHidden = H;
  static constexpr int kBatch = B;
};

template <typename... Pairs>
struct SizeList {};

// The first pair is the default. CCGE_REDUCED_TRAIN_SIZES (CMake option of the same name, on
// in the sanitizer presets) keeps two pairs: the sanitizers check the same template code at
// a fraction of the compile time, and the tests use the default pair.
#ifdef CCGE_REDUCED_TRAIN_SIZES
using SupportedSizes = SizeList<NetSizes<64, 64>, NetSizes<128, 256>>;
#else
using SupportedSizes = SizeList<NetSizes<64, 64>, NetSizes<128, 128>, NetSizes<128, 256>,
                                NetSizes<128, 512>, NetSizes<256, 256>>;
#endif
inline constexpr int kDefaultHidden = 64;
inline constexpr int kDefaultBatch = 64;

// The replay store's capacity (transitions). The paper's tables use 300k; its appendix on
// Ant-v4 finds 500k reduces CCGE's late-run degradation. On QuadX-Waypoints 500k keeps the
// oracle-guided flights of the first ~170k steps for a whole 500k-step run, and the crash rate
// over 400-500k falls from 6.9% to 2.1% (20 seeds; docs/results.md, "Replay capacity 500k
// instead of 300k"). A checkpoint records the capacity; one written with another is refused.
inline constexpr int kReplayCapacity = 500000;

// Calls f(NetSizes<H, B>{}) for the supported pair (hidden, batch) and returns true, or
// returns false when the pair is not supported. f is instantiated for every supported pair.
template <typename F>
bool with_sizes(int hidden, int batch, F&& f) {
  return []<typename... P>(SizeList<P...>, int h, int b, F& fn) {
    return ((P::kHidden == h && P::kBatch == b ? (fn(P{}), true) : false) || ...);
  }(SupportedSizes{}, hidden, batch, f);
}

inline bool sizes_supported(int hidden, int batch) {
  return with_sizes(hidden, batch, [](auto) {});
}

// "64/64, 128/128, 128/256, 128/512, 256/256" (hidden/batch).
inline std::string supported_sizes_text() {
  std::string s;
  []<typename... P>(SizeList<P...>, std::string& out) {
    ((out +=
      (out.empty() ? "" : ", ") + std::to_string(P::kHidden) + "/" + std::to_string(P::kBatch)),
     ...);
  }(SupportedSizes{}, s);
  return s;
}

// "64, 128, 256": the hidden widths, each once, in list order.
inline std::string supported_hidden_text() {
  std::string s;
  []<typename... P>(SizeList<P...>, std::string& out) {
    constexpr int widths[] = {P::kHidden...};
    for (std::size_t i = 0; i < sizeof...(P); ++i) {
      bool seen = false;
      for (std::size_t k = 0; k < i; ++k) seen = seen || widths[k] == widths[i];
      if (!seen) out += (out.empty() ? "" : ", ") + std::to_string(widths[i]);
    }
  }(SupportedSizes{}, s);
  return s;
}

}  // namespace ccge::host::train
