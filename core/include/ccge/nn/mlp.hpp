// Multi-layer perceptron with compile-time layer sizes.
//
//   using Actor = ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::ReLU>;           // identity output
//   using Head  = ccge::nn::Mlp<float, 24, 64, 64, 2, ccge::nn::ReLU, ccge::nn::Softplus>;
//
// Template arguments: the scalar, then the layer widths (input first, output last), then the
// hidden activation and optionally the output activation (identity by default).
//
// Memory: the parameters are one flat, 64-byte aligned array inside the Mlp (each weight
// matrix and bias vector starts on a 16-element boundary; the padding stays zero), so that
// optimizers, Polyak averaging, clipping and serialisation work on a single vector. Weights
// are stored column-major (out x in; serialisation writes PyTorch's row-major order): a
// batch-1 forward pass is then a sum of weight columns scaled by the inputs, which vectorises
// on x86 and keeps a block of outputs in registers on Cortex-M. Activations, deltas and the input
// gradient live in a caller-owned Workspace<Batch>, so one network serves several batch
// sizes without copies; parameter gradients live in a caller-owned Gradient. Nothing here
// allocates; large instances belong in static storage or an arena, never on the stack.
//
// Batches are column-major matrices with one sample per column: input (inputs x Batch).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "ccge/eigen.hpp"
#include "ccge/nn/activation.hpp"
#include "ccge/nn/kernels/eigen_gemm.hpp"
#include "ccge/nn/kernels/gemm_avx512.hpp"
#include "ccge/nn/kernels/matvec.hpp"
#include "ccge/rng.hpp"

namespace ccge::nn {

namespace detail {

// Storage segments start on 16-element boundaries (64 bytes for float).
constexpr int pad16(int n) noexcept { return (n + 15) / 16 * 16; }

template <typename V>
constexpr long long spec_value(V v) noexcept {
  return static_cast<long long>(v);
}

// Parses <sizes..., hidden activation [, output activation]>.
template <auto... Spec>
struct MlpShape {
  static constexpr int kCount = sizeof...(Spec);
  static constexpr std::array<bool, kCount> kIsActivation = {
      std::is_same_v<std::remove_cv_t<decltype(Spec)>, Activation>...};
  static constexpr std::array<long long, kCount> kRaw = {spec_value(Spec)...};

  static constexpr int kNumSizes = [] {
    int n = 0;
    while (n < kCount && !kIsActivation[n]) ++n;
    return n;
  }();
  static constexpr int kNumActivations = kCount - kNumSizes;

  static constexpr bool kWellFormed = [] {
    for (int i = kNumSizes; i < kCount; ++i)
      if (!kIsActivation[i]) return false;
    if (kNumActivations < 1 || kNumActivations > 2 || kNumSizes < 2) return false;
    for (int i = 0; i < kNumSizes; ++i)
      if (kRaw[i] < 1 || kRaw[i] > (1 << 16)) return false;
    return true;
  }();

  static constexpr int size(int i) noexcept { return static_cast<int>(kRaw[i]); }
  static constexpr Activation hidden() noexcept { return static_cast<Activation>(kRaw[kNumSizes]); }
  static constexpr Activation output() noexcept {
    return kNumActivations == 2 ? static_cast<Activation>(kRaw[kNumSizes + 1])
                                : Activation::Identity;
  }
};

}  // namespace detail

template <typename T, auto... Spec>
class Mlp {
  using Shape = detail::MlpShape<Spec...>;
  static_assert(std::is_floating_point_v<T>, "Mlp scalar must be float or double");
  static_assert(Shape::kWellFormed,
                "Mlp<T, in, hidden..., out, hidden activation [, output activation]>: at least "
                "two positive sizes (<= 65536), then one or two ccge::nn::Activation values");

 public:
  using Scalar = T;
  static constexpr int kLayers = Shape::kNumSizes - 1;
  static constexpr int kInputs = Shape::size(0);
  static constexpr int kOutputs = Shape::size(Shape::kNumSizes - 1);
  static constexpr Activation kHiddenActivation = Shape::hidden();
  static constexpr Activation kOutputActivation = Shape::output();

  // Width of layer boundary i: 0 is the input, kLayers the output.
  static constexpr int width(int i) noexcept { return Shape::size(i); }
  template <int L>
  static constexpr int kIn = width(L);
  template <int L>
  static constexpr int kOut = width(L + 1);
  template <int L>
  static constexpr Activation kActivation =
      L + 1 == kLayers ? kOutputActivation : kHiddenActivation;

  // Batched products go through the AVX-512 kernel where it exists (float only), else Eigen.
  static constexpr bool kUseAvx512Gemm = std::is_same_v<T, float> && kernels::avx512::kAvailable;

  // Products the AVX-512 GEMM computes transposed, because its 16-row vectors would be mostly
  // empty the direct way (docs/benchmarks.md): a layer with at most 8 outputs (forward as
  // y^T = x^T W^T, one sample per row; weight gradient as gw^T = x dz^T), and the input gradient
  // of an input whose width is not a multiple of 16 (as dx^T = dz^T W). Each element is summed
  // in the same order as the direct product, so the results are bit for bit the same.
  // Batch > 2 only: the workspace has the scratch for them from batch 2 on, and batches 1 and 2
  // take the matrix-vector kernels forward.
  template <int L, int Batch>
  static constexpr bool kTransposedWeightGradient = Batch > 2 &&
                                                    width(L + 1) <= 8 && kUseAvx512Gemm;
  template <int L, int Batch>
  static constexpr bool kTransposedForward = kernels::avx512::supports_transposed_a(Batch,
                                                                                    width(L)) &&
                                             kTransposedWeightGradient<L, Batch>;
  // Whether the AVX-512 GEMM can compute the first layer's input gradient transposed at all;
  // the workspace then reserves the scratch for its result.
  template <int Batch>
  static constexpr bool kCanTransposeInputGradient =
      kernels::avx512::supports_transposed_a(Batch, width(1)) && Batch > 2 && kUseAvx512Gemm;
  template <int Batch>
  static constexpr bool kTransposedInputGradient =
      width(0) % 16 != 0 && kCanTransposeInputGradient<Batch>;

  // Widest layer output (sizes the backward ping-pong buffers).
  static constexpr int kMaxOutWidth = [] {
    int m = 0;
    for (int i = 1; i <= kLayers; ++i) m = width(i) > m ? width(i) : m;
    return m;
  }();

  // Offsets into the flat parameter array.
  static constexpr int weight_offset(int layer) noexcept {
    int offset = 0;
    for (int l = 0; l < layer; ++l)
      offset += detail::pad16(width(l) * width(l + 1)) + detail::pad16(width(l + 1));
    return offset;
  }
  static constexpr int bias_offset(int layer) noexcept {
    return weight_offset(layer) + detail::pad16(width(layer) * width(layer + 1));
  }
  // Length of the flat (padded) parameter array.
  static constexpr int kParams = weight_offset(kLayers);
  // Number of real parameters (what a framework would report; what is serialised).
  static constexpr int kLogicalParams = [] {
    int n = 0;
    for (int l = 0; l < kLayers; ++l) n += width(l) * width(l + 1) + width(l + 1);
    return n;
  }();
  // Multiply-accumulates of one sample's forward pass.
  static constexpr long long kMacsPerSample = [] {
    long long n = 0;
    for (int l = 0; l < kLayers; ++l) n += static_cast<long long>(width(l)) * width(l + 1);
    return n;
  }();

  template <int L>
  using WeightMatrix =
      Eigen::Matrix<T, kOut<L>, kIn<L>,
                    (kOut<L> == 1 && kIn<L> != 1) ? Eigen::RowMajor : Eigen::ColMajor>;
  template <int L>
  using BiasVector = Eigen::Matrix<T, kOut<L>, 1>;
  template <int Rows, int Batch>
  using BatchMatrix = Eigen::Matrix<T, Rows, Batch>;
  template <int Batch>
  using InputBatch = BatchMatrix<kInputs, Batch>;
  template <int Batch>
  using OutputBatch = BatchMatrix<kOutputs, Batch>;

  // A flat array shaped like the parameters: the network itself and its gradients.
  class Buffer {
   public:
    T* data() noexcept { return data_; }
    const T* data() const noexcept { return data_; }
    static constexpr int size() noexcept { return kParams; }
    void set_zero() noexcept {
      for (T& x : data_) x = T(0);
    }

    template <int L>
    Eigen::Map<WeightMatrix<L>, Eigen::AlignedMax> weight() noexcept {
      return Eigen::Map<WeightMatrix<L>, Eigen::AlignedMax>(data_ + weight_offset(L));
    }
    template <int L>
    Eigen::Map<const WeightMatrix<L>, Eigen::AlignedMax> weight() const noexcept {
      return Eigen::Map<const WeightMatrix<L>, Eigen::AlignedMax>(data_ + weight_offset(L));
    }
    template <int L>
    Eigen::Map<BiasVector<L>, Eigen::AlignedMax> bias() noexcept {
      return Eigen::Map<BiasVector<L>, Eigen::AlignedMax>(data_ + bias_offset(L));
    }
    template <int L>
    Eigen::Map<const BiasVector<L>, Eigen::AlignedMax> bias() const noexcept {
      return Eigen::Map<const BiasVector<L>, Eigen::AlignedMax>(data_ + bias_offset(L));
    }

   private:
    alignas(64) T data_[kParams] = {};
  };

  using Gradient = Buffer;

  // Per-batch-size scratch: the input, every layer's output, two ping-pong delta buffers and
  // the gradient with respect to the input.
  template <int Batch>
  class Workspace {
    static_assert(Batch >= 1, "batch size must be positive");

   public:
    static constexpr int kBatch = Batch;

    Eigen::Map<InputBatch<Batch>, Eigen::AlignedMax> input() noexcept {
      return Eigen::Map<InputBatch<Batch>, Eigen::AlignedMax>(storage_ + kInputOffset);
    }
    Eigen::Map<const InputBatch<Batch>, Eigen::AlignedMax> input() const noexcept {
      return Eigen::Map<const InputBatch<Batch>, Eigen::AlignedMax>(storage_ + kInputOffset);
    }
    // Output of layer L (after its activation).
    template <int L>
    Eigen::Map<BatchMatrix<kOut<L>, Batch>, Eigen::AlignedMax> activation() noexcept {
      return Eigen::Map<BatchMatrix<kOut<L>, Batch>, Eigen::AlignedMax>(storage_ +
                                                                        activation_offset(L));
    }
    template <int L>
    Eigen::Map<const BatchMatrix<kOut<L>, Batch>, Eigen::AlignedMax> activation() const noexcept {
      return Eigen::Map<const BatchMatrix<kOut<L>, Batch>, Eigen::AlignedMax>(storage_ +
                                                                              activation_offset(L));
    }
    Eigen::Map<const OutputBatch<Batch>, Eigen::AlignedMax> output() const noexcept {
      return activation<kLayers - 1>();
    }
    // dLoss/dInput, filled by backward() when asked for.
    Eigen::Map<const InputBatch<Batch>, Eigen::AlignedMax> input_gradient() const noexcept {
      return Eigen::Map<const InputBatch<Batch>, Eigen::AlignedMax>(storage_ + kInputGradOffset);
    }
    // dLoss/d(the last Rows inputs), Rows x Batch, filled by backward_input_tail<Rows>() (in
    // the same storage as input_gradient(), which it overwrites).
    template <int Rows>
    Eigen::Map<const BatchMatrix<Rows, Batch>, Eigen::AlignedMax> input_gradient_tail()
        const noexcept {
      static_assert(Rows >= 1 && Rows <= kInputs, "the tail is 1 to kInputs rows");
      return Eigen::Map<const BatchMatrix<Rows, Batch>, Eigen::AlignedMax>(storage_ +
                                                                           kInputGradOffset);
    }

   private:
    friend class Mlp;
    static constexpr int activation_offset(int layer) noexcept {
      int offset = detail::pad16(kInputs * Batch);
      for (int l = 0; l < layer; ++l) offset += detail::pad16(width(l + 1) * Batch);
      return offset;
    }
    static constexpr int kInputOffset = 0;
    static constexpr int kDeltaSize = detail::pad16(kMaxOutWidth * Batch);
    static constexpr int kDeltaOffset = activation_offset(kLayers);
    static constexpr int kInputGradOffset = kDeltaOffset + 2 * kDeltaSize;
    static constexpr int kLargestWeight = [] {
      int m = 0;
      for (int l = 0; l < kLayers; ++l)
        m = width(l) * width(l + 1) > m ? width(l) * width(l + 1) : m;
      return m;
    }();
    // Transposed weights for the AVX-512 input-gradient product, and the GEMM's panel copy
    // (kernels::avx512::packs_a); both empty where the batched products do not use them.
    static constexpr bool kGemmScratch = kUseAvx512Gemm && Batch > 1;
    static constexpr int kWidest = [] {
      int m = Batch;
      for (int i = 0; i <= kLayers; ++i) m = width(i) > m ? width(i) : m;
      return m;
    }();
    static constexpr int kTransposeOffset = kInputGradOffset + detail::pad16(kInputs * Batch);
    // The transposed products' results (Batch x outputs, or Batch x inputs) before they are
    // turned back; the input-gradient weights' transpose (at most the largest weight matrix).
    static constexpr int kTransposedResult = [] {
      int m = kLargestWeight;
      for (int l = 0; l < kLayers; ++l)
        if (width(l + 1) <= 8 && Batch * width(l + 1) > m) m = Batch * width(l + 1);
      if (kCanTransposeInputGradient<Batch> && Batch * width(0) > m) m = Batch * width(0);
      return m;
    }();
    static constexpr int kTransposeSize = kGemmScratch ? detail::pad16(kTransposedResult) : 0;
    static constexpr int kPackOffset = kTransposeOffset + kTransposeSize;
    static constexpr int kPackSize =
        kGemmScratch ? detail::pad16(kernels::avx512::pack_floats(kWidest)) : 0;
    static constexpr int kStorage = kPackOffset + kPackSize;
    T* transpose_scratch() noexcept { return storage_ + kTransposeOffset; }
    T* pack_scratch() noexcept {
      if constexpr (kGemmScratch) {
        return storage_ + kPackOffset;
      } else {
        return nullptr;
      }
    }

    // dLoss/d(output of layer L); layers alternate between the two buffers.
    template <int L>
    Eigen::Map<BatchMatrix<kOut<L>, Batch>, Eigen::AlignedMax> delta() noexcept {
      return Eigen::Map<BatchMatrix<kOut<L>, Batch>, Eigen::AlignedMax>(storage_ + kDeltaOffset +
                                                                        (L % 2) * kDeltaSize);
    }
    Eigen::Map<InputBatch<Batch>, Eigen::AlignedMax> input_gradient_mut() noexcept {
      return Eigen::Map<InputBatch<Batch>, Eigen::AlignedMax>(storage_ + kInputGradOffset);
    }

    alignas(64) T storage_[kStorage] = {};
  };

  struct BackwardOptions {
    bool input_gradient = false;  // also compute dLoss/dInput into the workspace
    bool accumulate = false;      // add to the Gradient instead of overwriting it
  };

  Mlp() noexcept = default;

  T* data() noexcept { return params_.data(); }
  const T* data() const noexcept { return params_.data(); }
  Buffer& params() noexcept { return params_; }
  const Buffer& params() const noexcept { return params_; }
  template <int L>
  auto weight() noexcept {
    return params_.template weight<L>();
  }
  template <int L>
  auto weight() const noexcept {
    return params_.template weight<L>();
  }
  template <int L>
  auto bias() noexcept {
    return params_.template bias<L>();
  }
  template <int L>
  auto bias() const noexcept {
    return params_.template bias<L>();
  }

  // PyTorch's nn.Linear default: weights and biases ~ U(-1/sqrt(in), 1/sqrt(in)), drawn layer
  // by layer, weights in row-major order, then the bias.
  void init(Rng& rng) noexcept {
    params_.set_zero();
    init_layer<0>(rng);
  }

  // Forward pass on ws.input(); the result is ws.output().
  template <int Batch>
  void forward(Workspace<Batch>& ws) const noexcept {
    forward_layer<Batch, 0>(ws);
  }

  // Copies x into ws.input(), runs forward and returns ws.output().
  template <int Batch, typename DerivedX>
  Eigen::Map<const OutputBatch<Batch>, Eigen::AlignedMax> forward(
      const Eigen::MatrixBase<DerivedX>& x, Workspace<Batch>& ws) const noexcept {
    ws.input() = x;
    forward(ws);
    return ws.output();
  }

  // Backward pass after forward(ws) on the same workspace. d_output = dLoss/dOutput
  // (kOutputs x Batch). Parameter gradients go to *grad (skipped if grad is null);
  // dLoss/dInput to ws.input_gradient() when options.input_gradient is set.
  template <int Batch, typename DerivedD>
  void backward(Workspace<Batch>& ws, const Eigen::MatrixBase<DerivedD>& d_output, Gradient* grad,
                BackwardOptions options = {}) const noexcept {
    ws.template delta<kLayers - 1>() = d_output;
    backward_layer<Batch, kLayers - 1, false, 0>(ws, grad, options);
  }

  // Backward pass for dLoss/d(the last Rows inputs) alone, after forward(ws): the result is
  // ws.input_gradient_tail<Rows>(); no parameter gradients. SAC's actor step needs each
  // critic's gradient with respect to the action only, its last inputs: the first layer's
  // input-gradient product then has Rows rows instead of kInputs. Each element is summed in
  // the same order as by backward() with input_gradient, so with the AVX-512 GEMM the values
  // are the same bits as the bottom rows of input_gradient().
  template <int Rows, int Batch, typename DerivedD>
  void backward_input_tail(Workspace<Batch>& ws,
                           const Eigen::MatrixBase<DerivedD>& d_output) const noexcept {
    static_assert(Rows >= 1 && Rows <= kInputs, "the tail is 1 to kInputs rows");
    ws.template delta<kLayers - 1>() = d_output;
    backward_layer<Batch, kLayers - 1, false, Rows>(ws, nullptr, {.input_gradient = true});
  }

 private:
  template <int L>
  void init_layer(Rng& rng) noexcept {
    const float bound = 1.0f / std::sqrt(static_cast<float>(kIn<L>));
    auto w = weight<L>();
    for (int r = 0; r < kOut<L>; ++r)
      for (int c = 0; c < kIn<L>; ++c) w(r, c) = static_cast<T>(rng.uniform(-bound, bound));
    auto b = bias<L>();
    for (int r = 0; r < kOut<L>; ++r) b(r) = static_cast<T>(rng.uniform(-bound, bound));
    if constexpr (L + 1 < kLayers) init_layer<L + 1>(rng);
  }

  // Whether the AVX-512 input-gradient product of layer L also applies the ReLU derivative of
  // layer L - 1 (its epilogue), so that backward_layer<L - 1> must not.
  template <int L, int Batch>
  static constexpr bool kFusesDerivative = kUseAvx512Gemm && (Batch > 1) && (L > 0) &&
                                           (kActivation<(L > 0 ? L - 1 : 0)> == Activation::ReLU);

  // out(In x Batch) = W_L^T dz. With AVX-512 the kernel needs W^T column-major, so the weights
  // are transposed into the workspace first (In x Out copies against In x Out x Batch FMAs).
  // With kFusesDerivative<L>, out is also masked by the ReLU derivative of layer L - 1.
  template <int L, int Batch, typename DerivedDz>
  void input_gradient_product(Workspace<Batch>& ws, const DerivedDz& dz, T* out) const noexcept {
    if constexpr (kUseAvx512Gemm && Batch > 1) {
      using kernels::avx512::Epilogue;
      constexpr Epilogue kEpilogue =
          kFusesDerivative<L, Batch> ? Epilogue::ReLUMask : Epilogue::Overwrite;
      const T* mask = nullptr;
      if constexpr (kFusesDerivative<L, Batch>) mask = ws.template activation<L - 1>().data();
      if constexpr (kernels::avx512::supports_transposed_a(kIn<L>, kOut<L>)) {
        // W's columns are W^T's rows: the kernel transposes them while packing its panels.
        kernels::avx512::gemm_transposed_a<kIn<L>, Batch, kOut<L>, kOut<L>, 1, kOut<L>, kIn<L>,
                                           kEpilogue>(weight<L>().data(), dz.data(), out, mask,
                                                      ws.pack_scratch());
      } else {
        Eigen::Map<Eigen::Matrix<T, kIn<L>, kOut<L>>, Eigen::AlignedMax> wt(ws.transpose_scratch());
        wt = weight<L>().transpose();
        kernels::avx512::gemm<kIn<L>, Batch, kOut<L>, kIn<L>, 1, kOut<L>, kIn<L>, kEpilogue>(
            wt.data(), dz.data(), out, mask, ws.pack_scratch());
      }
    } else {
      kernels::gemm<T, kIn<L>, Batch, kOut<L>, true, false>(weight<L>().data(), dz.data(), out,
                                                            false);
    }
  }

  // ws.input_gradient_tail<Rows>() = (the last Rows columns of W_0)^T dz (Rows = kIn<0>: the
  // whole input gradient). With AVX-512 as dx^T(Batch x Rows) = dz^T W_0(:, tail), one sample
  // per row (for a narrow Rows, or an input width that is not a multiple of 16), then turned
  // back: dz^T is dz read row-major, B(k = output, j = input) = W(k, kFirst + j) =
  // w[k + (kFirst + j) * Out], the tail columns of the column-major W_0 being contiguous.
  template <int Rows, int Batch, typename DerivedDz>
  void input_gradient_tail_product(Workspace<Batch>& ws, const DerivedDz& dz) const noexcept {
    constexpr int kFirst = kIn<0> - Rows;
    T* out = ws.input_gradient_mut().data();
    if constexpr (kCanTransposeInputGradient<Batch>) {
      using kernels::avx512::Epilogue;
      T* dxt = ws.transpose_scratch();
      kernels::avx512::gemm_transposed_a<Batch, Rows, kOut<0>, kOut<0>, 1, kOut<0>, Batch,
                                         Epilogue::Overwrite>(
          dz.data(), weight<0>().data() + kFirst * kOut<0>, dxt, nullptr, ws.pack_scratch());
      kernels::avx512::transpose<Batch, Rows>(dxt, out, false);
    } else {
      kernels::gemm<T, Rows, Batch, kOut<0>, true, false>(weight<0>().data() + kFirst * kOut<0>,
                                                          dz.data(), out, false);
    }
  }

  // The input of layer L: the network input or the previous layer's output.
  template <int L, int Batch>
  static auto layer_input(const Workspace<Batch>& ws) noexcept {
    if constexpr (L == 0) {
      return ws.input();
    } else {
      return ws.template activation<L - 1>();
    }
  }

  template <int Batch, int L>
  void forward_layer(Workspace<Batch>& ws) const noexcept {
    // The AVX-512 kernels (batched product, and the matrix-vector ones for most shapes) apply
    // a ReLU on their store; every other path activates after.
    constexpr bool kFusedRelu = (kActivation<L> == Activation::ReLU) &&
                                (Batch > 2 ? kUseAvx512Gemm && !kTransposedForward<L, Batch>
                                           : kernels::kMatvecFusesRelu<T, kOut<L>, kIn<L>>);
    auto y = ws.template activation<L>();
    if constexpr (kTransposedForward<L, Batch>) {
      // y^T(Batch x Out) = x^T W^T + bias per column: x^T is x read row-major (transposed in
      // registers while packing), W^T(k, o) = W(o, k) = w[o + k * Out].
      using kernels::avx512::Epilogue;
      T* yt = ws.transpose_scratch();
      kernels::avx512::gemm_transposed_a<Batch, kOut<L>, kIn<L>, kIn<L>, kOut<L>, 1, Batch,
                                         Epilogue::ColumnBias>(
          layer_input<L>(ws).data(), weight<L>().data(), yt, bias<L>().data(), ws.pack_scratch());
      kernels::avx512::transpose<Batch, kOut<L>>(yt, y.data(), false);
    } else if constexpr (Batch == 1) {
      kernels::matvec_bias<T, kOut<L>, kIn<L>, kFusedRelu>(weight<L>().data(), bias<L>().data(),
                                                           layer_input<L>(ws).data(), y.data());
    } else if constexpr (Batch == 2) {
      // Latency-bound at this width: the GEMM's tiles are mostly empty; two matrix-vector
      // products sharing their weight loads are faster (bench_learner ActPart).
      kernels::matvec2_bias<T, kOut<L>, kIn<L>, kFusedRelu>(weight<L>().data(), bias<L>().data(),
                                                            layer_input<L>(ws).data(), y.data());
    } else if constexpr (kUseAvx512Gemm) {
      // The bias (and a ReLU) are the kernel's epilogue: no separate pass over y.
      using kernels::avx512::Epilogue;
      kernels::avx512::gemm<kOut<L>, Batch, kIn<L>, kOut<L>, 1, kIn<L>, kOut<L>,
                            kFusedRelu ? Epilogue::BiasReLU : Epilogue::Bias>(
          weight<L>().data(), layer_input<L>(ws).data(), y.data(), bias<L>().data(),
          ws.pack_scratch());
    } else {
      // Start from the bias: the product accumulates into y, which saves a pass over it.
      y = bias<L>().template replicate<1, Batch>();
      kernels::gemm<T, kOut<L>, Batch, kIn<L>, false, false>(
          weight<L>().data(), layer_input<L>(ws).data(), y.data(), true);
    }
    if constexpr (!kFusedRelu) activate_in_place<kActivation<L>>(y);
    if constexpr (L + 1 < kLayers) forward_layer<Batch, L + 1>(ws);
  }

  // On entry ws.delta<L>() holds dLoss/d(output of layer L), already multiplied by the
  // activation's derivative when DerivativeApplied (the previous product's epilogue did it).
  // TailRows > 0: the input gradient of the last TailRows inputs only (backward_input_tail).
  template <int Batch, int L, bool DerivativeApplied, int TailRows>
  void backward_layer(Workspace<Batch>& ws, Gradient* grad,
                      const BackwardOptions& options) const noexcept {
    auto dz = ws.template delta<L>();
    if constexpr (!DerivativeApplied) {
      multiply_by_derivative<kActivation<L>>(dz, ws.template activation<L>());
    }
    if (grad != nullptr) {
      auto gw = grad->template weight<L>();
      auto gb = grad->template bias<L>();
      const auto x = layer_input<L>(ws);
      if constexpr (kUseAvx512Gemm) {
        // gw(Out x In) = dz(Out x Batch) * x^T: B(k = sample, j = input) = x[j + k * In].
        using kernels::avx512::Epilogue;
        if constexpr (kTransposedWeightGradient<L, Batch>) {
          // gw^T(In x Out) = x(In x Batch) dz^T: B(k = sample, j = output) = dz[j + k * Out].
          T* gwt = ws.transpose_scratch();
          kernels::avx512::gemm<kIn<L>, kOut<L>, Batch, kIn<L>, kOut<L>, 1, kIn<L>,
                                Epilogue::Overwrite>(x.data(), dz.data(), gwt, nullptr,
                                                     ws.pack_scratch());
          kernels::avx512::transpose<kIn<L>, kOut<L>>(gwt, gw.data(), options.accumulate);
          kernels::avx512::row_sums<kOut<L>, Batch>(dz.data(), gb.data(), options.accumulate);
        } else if (options.accumulate) {
          // The bias gradient (dz's row sums) with it, from the same pass over dz.
          kernels::avx512::gemm_and_row_sums<kOut<L>, kIn<L>, Batch, kIn<L>, 1,
                                             Epilogue::Accumulate>(
              dz.data(), x.data(), gw.data(), ws.pack_scratch(), gb.data(), true);
        } else {
          kernels::avx512::gemm_and_row_sums<kOut<L>, kIn<L>, Batch, kIn<L>, 1,
                                             Epilogue::Overwrite>(
              dz.data(), x.data(), gw.data(), ws.pack_scratch(), gb.data(), false);
        }
      } else {
        kernels::gemm<T, kOut<L>, kIn<L>, Batch, false, true>(dz.data(), x.data(), gw.data(),
                                                              options.accumulate);
        if (options.accumulate) {
          gb += dz.rowwise().sum();
        } else {
          gb = dz.rowwise().sum();
        }
      }
    }
    if constexpr (L > 0) {
      input_gradient_product<L>(ws, dz, ws.template delta<L - 1>().data());
      backward_layer<Batch, L - 1, kFusesDerivative<L, Batch>, TailRows>(ws, grad, options);
    } else if constexpr (TailRows > 0) {
      input_gradient_tail_product<TailRows>(ws, dz);
    } else {
      if (options.input_gradient) {
        if constexpr (kTransposedInputGradient<Batch>) {
          input_gradient_tail_product<kIn<0>>(ws, dz);  // every input: the whole W_0
        } else {
          input_gradient_product<0>(ws, dz, ws.input_gradient_mut().data());
        }
      }
    }
  }

  Buffer params_;
};

}  // namespace ccge::nn
