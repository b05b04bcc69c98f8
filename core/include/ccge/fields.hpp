// Fields of a settings struct, as a visitor sees them. A struct lists its fields once, in one
// function (`for_each_field(settings, f)` calls f with one descriptor per field, in a fixed
// order), and everything that handles settings follows from that list: validation, the
// command line (the flag is the name with '-' for '_': actor_lr is --actor-lr), files
// (checkpoints write the values in list order) and reports (summary.json names them).
//
//   Number<T>   an integer or float with its valid interval (NaN is never valid)
//   Choice<E>   an enum stored as uint8, with the name of each value
//   Flag        a bool
//   Seed        any uint64
//
// A descriptor refers to the field (T&, or const T& when visiting a const struct).
//
// In files a struct is its fields' values in list order, each as its own little-endian type
// (a Number as T, a Choice or Flag as one byte, a Seed as 8 bytes): put_fields(), get_fields().
// A file may hold fewer fields than the list has now (it was written before the later ones
// existed): get_fields(reader, s, count) reads the first count and leaves the rest as they
// are (the defaults). So fields are only ever appended to a list, never reordered or removed.
// Freestanding: no allocation, usable on the target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "ccge/bytes.hpp"

namespace ccge {

template <typename T>
struct Number {
  using Value = std::remove_const_t<T>;
  const char* name;
  const char* help;
  T& value;
  Value min, max;
  bool min_open = false;  // min itself is excluded
  bool max_open = false;  // max itself is excluded

  static constexpr bool contains(Value v, Value lo, Value hi, bool lo_open, bool hi_open) noexcept {
    const bool above = lo_open ? v > lo : v >= lo;  // false for NaN
    const bool below = hi_open ? v < hi : v <= hi;
    return above && below;
  }
  constexpr bool valid(Value v) const noexcept { return contains(v, min, max, min_open, max_open); }
  constexpr bool valid() const noexcept { return valid(value); }
};

template <typename E>
struct Choice {
  using Value = std::remove_const_t<E>;
  const char* name;
  const char* help;
  E& value;
  const char* const* names;  // names[i] is Value(i)
  int count;

  constexpr bool valid() const noexcept {
    return static_cast<int>(static_cast<std::uint8_t>(value)) < count;
  }
  constexpr const char* value_name() const noexcept {
    return valid() ? names[static_cast<std::uint8_t>(value)] : "unknown";
  }
};

template <typename B>
struct Flag {
  const char* name;
  const char* help;
  B& value;
  constexpr bool valid() const noexcept { return true; }
};

template <typename U>
struct Seed {
  const char* name;
  const char* help;
  U& value;
  constexpr bool valid() const noexcept { return true; }
};

// The const-ness of a struct carried to its fields' types.
template <typename Struct, typename V>
using FieldRef = std::conditional_t<std::is_const_v<Struct>, const V, V>;

// The name of the first field of s that is not valid, or nullptr.
template <typename S>
constexpr const char* first_invalid_field(S& s) noexcept {
  const char* bad = nullptr;
  for_each_field(s, [&bad](const auto& field) {
    if (bad == nullptr && !field.valid()) bad = field.name;
  });
  return bad;
}

namespace detail {
template <typename D>
constexpr std::size_t stored_bytes(const D& field) noexcept {
  using V = std::remove_cvref_t<decltype(field.value)>;
  if constexpr (std::is_same_v<V, bool> || std::is_enum_v<V>)
    return 1;
  else
    return sizeof(V);
}
}  // namespace detail

// How many fields the list of S has.
template <typename S>
constexpr int field_count() noexcept {
  S s{};
  int n = 0;
  for_each_field(s, [&n](const auto&) { ++n; });
  return n;
}

// The bytes the first `count` fields of S take in a file (all of them when count < 0).
template <typename S>
constexpr std::size_t fields_bytes(int count = -1) noexcept {
  S s{};
  int i = 0;
  std::size_t n = 0;
  for_each_field(s, [&](const auto& field) {
    if (count < 0 || i < count) n += detail::stored_bytes(field);
    ++i;
  });
  return n;
}

template <typename S>
void put_fields(ByteWriter& w, const S& s) noexcept {
  for_each_field(s, [&w](const auto& field) {
    using V = std::remove_cvref_t<decltype(field.value)>;
    if constexpr (std::is_same_v<V, bool> || std::is_enum_v<V>)
      w.put(static_cast<std::uint8_t>(field.value));
    else
      w.put(field.value);
  });
}

// Reads the first `count` fields of S (all when count < 0). False when the bytes run out or a
// flag or choice holds a value it cannot (s is then partly written: read into a copy).
// Numbers are not range-checked here: validate the struct afterwards.
template <typename S>
bool get_fields(ByteReader& r, S& s, int count = -1) noexcept {
  bool ok = true;
  int i = 0;
  for_each_field(s, [&](auto field) {
    if (!ok || (count >= 0 && i >= count)) return;
    ++i;
    using V = std::remove_cvref_t<decltype(field.value)>;
    if constexpr (std::is_same_v<V, bool>) {
      std::uint8_t b = 0;
      ok = r.get(b) && b <= 1;
      if (ok) field.value = b != 0;
    } else if constexpr (std::is_enum_v<V>) {
      std::uint8_t b = 0;
      ok = r.get(b) && b < field.count;
      if (ok) field.value = static_cast<V>(b);
    } else {
      ok = r.get(field.value);
    }
  });
  return ok;
}

}  // namespace ccge
