// 3x3 stride-1 pad-1 convolution by Winograd F(2x2, 3x3) or F(4x4, 3x3): an input transform,
// the 16 or 36 products as one grouped 1x1 conv2d (the GEMM), and an output transform with the
// conv2d epilogue. They need 2.25x and 4x fewer multiply-adds than the direct convolution.
// Finite inputs give the direct result to float32 rounding (F(4x4) with larger transform
// coefficients, so a few times the rounding error of F(2x2)); a NaN or Inf spreads to its whole
// output tile (and an Inf can become NaN), unlike the direct convolution. Dilated convolutions (pad = dilation) are run on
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
    Conv2dWeights gemm;           // grouped 1x1: [positions * cout, channels]
  };
  std::vector<Chunk> chunks;
  std::optional<Tensor> bias;
  int cout = 0, cin = 0;
  int dilation = 1;
  int tile = 2;  // output tile: 2 for F(2x2,3x3), 4 for F(4x4,3x3)
};

// Transform positions of a tile size, (tile + 2)²: the groups of the GEMM.
int winograd_positions(int tile);

// Transformed weights U = G g Gᵀ, split into input-channel chunks of at most `chunk_channels`.
WinogradWeights winograd_weights(Program& program, const std::string& name, std::span<const float> weight,
                                 std::span<const float> bias, int cout, int cin, int chunk_channels, int dilation = 1,
                                 int tile = 2);

// Scratch shared by every Winograd convolution of a program (each is used in turn).
struct WinogradScratch {
  Tensor v, m;  // flat dedicated tensors
};
WinogradScratch make_winograd_scratch(Program& program, uint64_t v_elements, uint64_t m_elements);
// Output tiles of one layer; its scratch needs positions * tiles * channels elements for V (per
// chunk) and positions * tiles * cout for M.
uint64_t winograd_tiles(int h, int w, int dilation = 1, int tile = 2);

// out = act(conv3x3(x) + bias + residual); batch 1.
void conv2d_winograd(Program& program, const std::string& name, const Tensor& x, const WinogradWeights& w,
                     const Tensor& out, const WinogradScratch& scratch, Epilogue epilogue = {},
                     const Tensor* residual = nullptr);

}  // namespace dytanvo::rt::ops
