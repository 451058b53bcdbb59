// 3x3 stride-1 pad-1 convolution by Winograd F(2x2, 3x3): an input transform, the 16 products
// as one grouped 1x1 conv2d (the GEMM), and an output transform with the conv2d epilogue. It
// needs 2.25x fewer multiply-adds than the direct convolution. Finite inputs give the direct
// result to float32 rounding; a NaN or Inf spreads to its whole 2x2 output tile (and an Inf can
// become NaN), unlike the direct convolution. Dilated convolutions (pad = dilation) are run on
// their sub-lattices, with tiles of outputs `dilation` apart.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "runtime/ops/conv2d.h"

namespace dytanvo::rt::ops {

bool winograd_applies(const Conv2dGeometry& g);

struct WinogradWeights {
  struct Chunk {
    int begin = 0, channels = 0;  // input channels [begin, begin + channels)
    Conv2dWeights gemm;           // grouped 1x1: [16 * cout, channels]
  };
  std::vector<Chunk> chunks;
  std::optional<Tensor> bias;
  int cout = 0, cin = 0;
  int dilation = 1;
};

// Transformed weights U = G g Gᵀ, split into input-channel chunks of at most `chunk_channels`.
WinogradWeights winograd_weights(Program& program, const std::string& name, std::span<const float> weight,
                                 std::span<const float> bias, int cout, int cin, int chunk_channels, int dilation = 1);

// Scratch shared by every Winograd convolution of a program (each is used in turn).
struct WinogradScratch {
  Tensor v, m;  // flat dedicated tensors
};
WinogradScratch make_winograd_scratch(Program& program, uint64_t v_elements, uint64_t m_elements);
// Elements the scratch needs for one layer: V for `chunk_channels` channels, M for all outputs.
uint64_t winograd_tiles(int h, int w, int dilation = 1);

// out = act(conv3x3(x) + bias + residual); batch 1.
void conv2d_winograd(Program& program, const std::string& name, const Tensor& x, const WinogradWeights& w,
                     const Tensor& out, const WinogradScratch& scratch, Epilogue epilogue = {},
                     const Tensor* residual = nullptr);

}  // namespace dytanvo::rt::ops
