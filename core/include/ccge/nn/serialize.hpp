// Serialisation of an Mlp's parameters to a flat, self-describing buffer.
//
// Layout (little-endian, every integer a uint32):
//   "CCGE-NET" (8 bytes), format version, scalar size in bytes, number of layers L,
//   hidden activation, output activation, L + 1 widths, number of parameters P,
//   CRC-32 of the payload, CRC-32 of all preceding header bytes;
//   payload: P scalars, layer by layer: the weight matrix row-major (out x in), then the bias.
// The payload holds the logical parameters only (no alignment padding), in PyTorch's order,
// so a blob can be read without knowing ccge's memory layout.
//
// load() checks everything before it writes anything: on any error the network is untouched
// and the returned LoadError says what was wrong.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ccge/bytes.hpp"
#include "ccge/crc32.hpp"
#include "ccge/nn/mlp.hpp"

namespace ccge::nn {

inline constexpr char kNetMagic[8] = {'C', 'C', 'G', 'E', '-', 'N', 'E', 'T'};
inline constexpr std::uint32_t kNetFormatVersion = 1;

enum class LoadError : std::uint8_t {
  Ok = 0,
  Truncated,           // shorter than its own header says
  BadMagic,            // not a ccge network blob
  UnsupportedVersion,  // written by another format version
  CorruptHeader,       // header checksum mismatch
  ScalarMismatch,      // float blob into a double network or the reverse
  ShapeMismatch,       // layer count, widths, activations or parameter count differ
  LengthMismatch,      // bytes after the payload, or a payload of the wrong length
  CorruptPayload,      // payload checksum mismatch
  NonFiniteParameter,  // a NaN or infinity among the parameters
};

constexpr const char* describe(LoadError e) noexcept {
  switch (e) {
    case LoadError::Ok: return "ok";
    case LoadError::Truncated: return "truncated: fewer bytes than the header declares";
    case LoadError::BadMagic: return "not a ccge network (bad magic)";
    case LoadError::UnsupportedVersion: return "unsupported format version";
    case LoadError::CorruptHeader: return "corrupt header (checksum mismatch)";
    case LoadError::ScalarMismatch: return "scalar type differs (float vs double)";
    case LoadError::ShapeMismatch: return "network shape differs (layers, widths or activations)";
    case LoadError::LengthMismatch: return "length differs from the declared payload";
    case LoadError::CorruptPayload: return "corrupt parameters (checksum mismatch)";
    case LoadError::NonFiniteParameter: return "non-finite parameter value";
  }
  return "unknown error";
}

namespace detail {

// Header bytes for a network with L layers.
constexpr std::size_t net_header_size(std::uint32_t layers) noexcept {
  return sizeof(kNetMagic) + 4 * (5 + (layers + 1) + 3);
}

// Visits every logical parameter in serialised order: per layer the weights row by row
// (PyTorch's order, whatever the in-memory layout), then the bias.
template <int L = 0, typename Net, typename F>
void for_each_parameter(Net& net, F&& f) noexcept {
  auto w = net.template weight<L>();
  auto b = net.template bias<L>();
  for (int r = 0; r < w.rows(); ++r)
    for (int c = 0; c < w.cols(); ++c) f(w.coeffRef(r, c));
  for (int r = 0; r < b.size(); ++r) f(b.coeffRef(r));
  if constexpr (L + 1 < Net::kLayers) for_each_parameter<L + 1>(net, f);
}

}  // namespace detail

template <typename Net>
constexpr std::size_t serialized_size() noexcept {
  return detail::net_header_size(Net::kLayers) +
         sizeof(typename Net::Scalar) * static_cast<std::size_t>(Net::kLogicalParams);
}

// Writes the blob; returns its size, or 0 when capacity is too small (nothing meaningful
// is left in out then).
template <typename Net>
std::size_t save(const Net& net, std::uint8_t* out, std::size_t capacity) noexcept {
  constexpr std::size_t kHeader = detail::net_header_size(Net::kLayers);
  if (capacity < serialized_size<Net>()) return 0;

  // Payload first (its CRC goes into the header).
  ByteWriter payload(out + kHeader, capacity - kHeader);
  detail::for_each_parameter(net, [&](const auto& value) { payload.put(value); });
  const std::uint32_t payload_crc = crc32(out + kHeader, payload.size());

  ByteWriter header(out, kHeader);
  header.put(kNetMagic);
  header.put(kNetFormatVersion);
  header.put(static_cast<std::uint32_t>(sizeof(typename Net::Scalar)));
  header.put(static_cast<std::uint32_t>(Net::kLayers));
  header.put(static_cast<std::uint32_t>(Net::kHiddenActivation));
  header.put(static_cast<std::uint32_t>(Net::kOutputActivation));
  for (int i = 0; i <= Net::kLayers; ++i) header.put(static_cast<std::uint32_t>(Net::width(i)));
  header.put(static_cast<std::uint32_t>(Net::kLogicalParams));
  header.put(payload_crc);
  header.put(crc32(out, header.size()));
  if (header.overflow() || payload.overflow()) return 0;
  return header.size() + payload.size();
}

template <typename Net>
LoadError load(Net& net, const std::uint8_t* in, std::size_t size) noexcept {
  using T = typename Net::Scalar;
  ByteReader r(in, size);
  char magic[8];
  std::uint32_t version = 0;
  if (!r.get(magic)) return LoadError::Truncated;
  for (int i = 0; i < 8; ++i)
    if (magic[i] != kNetMagic[i]) return LoadError::BadMagic;
  if (!r.get(version)) return LoadError::Truncated;
  if (version != kNetFormatVersion) return LoadError::UnsupportedVersion;

  std::uint32_t scalar_bytes = 0, layers = 0, hidden = 0, output = 0;
  if (!r.get(scalar_bytes) || !r.get(layers)) return LoadError::Truncated;
  // Bound the declared header before trusting it for a checksum range.
  if (layers > 4096) return LoadError::CorruptHeader;
  const std::size_t header_size = detail::net_header_size(layers);
  if (size < header_size) return LoadError::Truncated;
  std::uint32_t stored_header_crc = 0;
  std::memcpy(&stored_header_crc, in + header_size - 4, 4);
  if (crc32(in, header_size - 4) != stored_header_crc) return LoadError::CorruptHeader;

  // The header is intact: now compare it with this network.
  if (scalar_bytes != sizeof(T)) return LoadError::ScalarMismatch;
  if (layers != static_cast<std::uint32_t>(Net::kLayers)) return LoadError::ShapeMismatch;
  r.get(hidden);
  r.get(output);
  if (hidden != static_cast<std::uint32_t>(Net::kHiddenActivation) ||
      output != static_cast<std::uint32_t>(Net::kOutputActivation))
    return LoadError::ShapeMismatch;
  for (int i = 0; i <= Net::kLayers; ++i) {
    std::uint32_t w = 0;
    r.get(w);
    if (w != static_cast<std::uint32_t>(Net::width(i))) return LoadError::ShapeMismatch;
  }
  std::uint32_t params = 0, payload_crc = 0;
  r.get(params);
  r.get(payload_crc);
  if (params != static_cast<std::uint32_t>(Net::kLogicalParams)) return LoadError::ShapeMismatch;

  const std::size_t payload_size = sizeof(T) * static_cast<std::size_t>(params);
  if (size < header_size + payload_size) return LoadError::Truncated;
  if (size != header_size + payload_size) return LoadError::LengthMismatch;
  const std::uint8_t* payload = in + header_size;
  if (crc32(payload, payload_size) != payload_crc) return LoadError::CorruptPayload;
  for (std::size_t i = 0; i < params; ++i) {
    T value;
    std::memcpy(&value, payload + i * sizeof(T), sizeof(T));
    if (!std::isfinite(value)) return LoadError::NonFiniteParameter;
  }

  // Everything checked: copy.
  ByteReader p(payload, payload_size);
  detail::for_each_parameter(net, [&](T& value) { p.get(value); });
  return LoadError::Ok;
}

}  // namespace ccge::nn
