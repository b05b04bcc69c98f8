// Fuzz target for the network blob loader (ccge/nn/serialize.hpp, policy.bin), on the shape
// of the small learner's actor (3-16-16-2, ReLU) in float, and the same bytes into the double
// network of that shape (the scalar check).
//
// Contracts checked, for the input as it is and with both checksums recomputed:
//   - a blob that loads re-saves to exactly its bytes, and its checksums are right (checked
//     with an independent CRC-32);
//   - a refused blob leaves every parameter of the network as it was (padding included).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "ccge/nn/serialize.hpp"
#include "ccge/rng.hpp"
#include "fuzz_common.hpp"
#include "fuzz_sizes.hpp"

namespace {

using namespace ccge;
using Net = fuzz::SmallNet;
using NetD = nn::Mlp<double, 3, 16, 16, 2, nn::ReLU>;
constexpr const char* kName = "fuzz_network";

template <typename N>
struct Subject {
  N net, baseline;
  Subject() {
    Rng rng(17);
    baseline.init(rng);
    net = baseline;
  }

  void check(const std::uint8_t* in, std::size_t size) {
    const nn::LoadError e = nn::load(net, in, size);
    if (e != nn::LoadError::Ok) {
      if (std::memcmp(net.data(), baseline.data(), sizeof(typename N::Scalar) * N::kParams) != 0)
        fuzz::fail(kName, "a refused blob changed the network");
      return;
    }
    std::vector<std::uint8_t> again(nn::serialized_size<N>());
    if (nn::save(net, again.data(), again.size()) != again.size())
      fuzz::fail(kName, "a loaded network does not save");
    if (!fuzz::same_bytes(again, in, size))
      fuzz::fail(kName, "a loaded blob does not re-save to the same bytes");
    const std::size_t header = nn::detail::net_header_size(N::kLayers);
    if (fuzz::bitwise_crc32(in, header - 4) != fuzz::get_u32(in + header - 4) ||
        fuzz::bitwise_crc32(in + header, size - header) != fuzz::get_u32(in + header - 8))
      fuzz::fail(kName, "a blob with a wrong checksum loaded");
    net = baseline;
  }
};

// Recomputes the payload and header checksums where the header's layer count puts them.
void repair(std::vector<std::uint8_t>& b) {
  if (b.size() < 20) return;
  const std::uint32_t layers = fuzz::get_u32(b.data() + 16);
  if (layers > 4096) return;
  const std::size_t header = nn::detail::net_header_size(layers);
  if (b.size() < header) return;
  fuzz::put_u32(b.data() + header - 8, fuzz::bitwise_crc32(b.data() + header, b.size() - header));
  fuzz::put_u32(b.data() + header - 4, fuzz::bitwise_crc32(b.data(), header - 4));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Subject<Net>* f = new Subject<Net>();
  static Subject<NetD>* d = new Subject<NetD>();
  f->check(data, size);
  d->check(data, size);
  std::vector<std::uint8_t> repaired = fuzz::bytes_of(data, size);
  repair(repaired);
  f->check(repaired.data(), repaired.size());
  d->check(repaired.data(), repaired.size());
  return 0;
}
