// 3x3 stride-1 pad-1 convolution by Winograd F(2x2, 3x3), F(4x4, 3x3) or F(6x6, 3x3): an input
// transform, the 16, 36 or 64 products as one grouped 1x1 conv2d (the GEMM), and an output
// transform with the conv2d epilogue. They need 2.25x, 4x and 5.06x fewer multiply-adds than the
// direct convolution. Finite inputs give the direct result to float32 rounding (the larger tiles
// with larger transform coefficients, so F(4x4) a few times the rounding error of F(2x2), and
// F(6x6) about 1.5x F(4x4)'s); a NaN or Inf spreads to its whole
// output tile (and an Inf can become NaN), unlike the direct convolution. Dilated convolutions
// (pad = dilation) are run on their sub-lattices, with tiles of outputs `dilation` apart.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "runtime/ops/conv2d.h"

namespace dytanvo::rt::ops {

bool winograd_applies(const Conv2dGeometry& g);

// Channels rounded up to whole quads of 4: what the GEMM's channel-quad input reads.
inline int quad_padded(int channels) { return (channels + 3) / 4 * 4; }

struct WinogradWeights {
  struct Chunk {
    int begin = 0, channels = 0;  // input channels [begin, begin + channels)
    int padded = 0;               // channels rounded up to a multiple of 4 (the GEMM reads quads)
    Conv2dWeights gemm;           // grouped 1x1: [positions * cout, padded], zero past channels
  };
  std::vector<Chunk> chunks;
  std::optional<Tensor> bias;
  int cout = 0, cin = 0;
  int dilation = 1;
  int tile = 2;  // output tile: 2 for F(2x2,3x3), 4 for F(4x4,3x3), 6 for F(6x6,3x3)
};

// Products the GEMM's lanes compute for an h x w output: positions times the tiles (whole tiles
// per sub-lattice of a dilated layer) that conv2d's workgroups cover on this device, the idle
// lanes of the last workgroup included. Comparable across tile sizes, for choosing one.
uint64_t winograd_lane_products(const Context& ctx, int h, int w, int dilation, int tile);

// Default cap on one chunk's transformed input, in bytes, well under lavapipe's 128 MiB
// storage-buffer range. The largest chunk sizes a program's shared scratch; 72 MiB still holds
// PWC-Net's level-2 dense block at 448x640 in one transform (71.1 MiB, shared by its layers;
// losing that made the matcher 1.3-1.7x slower at 24 MiB) and takes 20 MiB off the DytanVO loop.
constexpr uint64_t kWinogradMaxChunkBytes = 72u << 20;

// The most input channels per chunk whose transformed input fits `max_chunk_elements` (at least
// 1, at most cin, a multiple of 4 when less than cin and at least 4) for an h x w output.
int winograd_chunk_channels(int h, int w, int cin, int dilation, int tile,
                            uint64_t max_chunk_elements = kWinogradMaxChunkBytes / 4);

// Transformed weights U = G g Gᵀ, split into input-channel chunks of at most `chunk_channels`;
// `tile` is 2 for F(2x2,3x3), 4 for F(4x4,3x3) or 6 for F(6x6,3x3).
WinogradWeights winograd_weights(Program& program, const std::string& name, std::span<const float> weight,
                                 std::span<const float> bias, int cout, int cin, int chunk_channels, int dilation,
                                 int tile);

// Scratch elements: V for the largest chunk, M for all outputs. `cover` grows it to fit another
// layer too, so one scratch serves every Winograd convolution of a program.
struct WinogradScratchSize {
  uint64_t v = 0, m = 0;
  void cover(const WinogradScratchSize& other);
};
WinogradScratchSize winograd_scratch_size(const WinogradWeights& w, int h, int w_out);

// Scratch shared by every Winograd convolution of a program (each is used in turn). V holds the
// transform positions in sets of `position_group` interleaved texel by texel,
// V[k / G][c / 4][tile][k % G][c % 4], and so do the products M where they are in channel quads:
// G = 4 on CPU drivers, where the transforms' stores and loads then run in 9 (F(4x4)) or 16
// (F(6x6)) streams instead of 36 or 64, and 1 elsewhere.
// DYTANVO_WINOGRAD_INTERLEAVE=1|2|4 overrides it, for tuning.
struct WinogradScratch {
  Tensor v, m;  // flat dedicated tensors
  int position_group = 1;
};
// The sets a scratch made now on `context` gets (throws on a bad DYTANVO_WINOGRAD_INTERLEAVE).
int winograd_position_group(const Context& context);
WinogradScratch make_winograd_scratch(Program& program, const WinogradScratchSize& size);
// With the sets given (1, 2 or 4), for a caller that chose its tiles for them.
WinogradScratch make_winograd_scratch(Program& program, const WinogradScratchSize& size, int position_group);
// The same in the program's shared scratch (Program::shared_scratch): one pair of buffers for every
// caller, e.g. every network of a program, each of which keeps nothing in it between its own
// dispatch sequences.
WinogradScratch shared_winograd_scratch(Program& program, const WinogradScratchSize& size, int position_group);

// How a Winograd convolution's input and output are ordered. Channel quads (channel counts a
// multiple of 4) let a chain of Winograd convolutions hand over their tensors as RGBA texels: the
// output transform stores 4 channels of a pixel at once, the next input transform fetches them
// so (PWC-Net's context network, whose dilated tiles allow no row stores).
struct WinogradLayout {
  ChannelLayout input = ChannelLayout::Planar;
  ChannelLayout output = ChannelLayout::Planar;  // also the residual's
};

// out = act(conv3x3(x) + bias + residual); batch 1.
void conv2d_winograd(Program& program, const std::string& name, const Tensor& x, const WinogradWeights& w,
                     const Tensor& out, const WinogradScratch& scratch, Epilogue epilogue = {},
                     const Tensor* residual = nullptr, const WinogradLayout& layout = {});

// A transformed input in the scratch's V, kept for several convolutions that read channel
// suffixes [first, c) of one tensor `source` (c its channel count, first >= begin, first - begin a
// multiple of 4): a dense block's concatenation, where each layer writes its output in front of
// the channels it reads. Each channel is transformed once (winograd_transform), and each
// convolution's GEMM reads the channels it needs of every position (conv2d_winograd_transformed).
// Layout V[k][c/4][t][c%4] as in conv2d_winograd, with c counted from `begin` and
// padded() channels per position for all of them.
struct WinogradInput {
  Tensor source;  // batch 1
  int begin = 0;  // the lowest channel any convolution reads
  int tile = 2, dilation = 1;
  Tensor v;       // the scratch's V
  int position_group = 1;  // the scratch's
  int padded() const { return quad_padded(source.c() - begin); }
};
// The shared input of source channels [begin, c), or none when their transform does not fit the
// scratch's V (the convolutions then go on one by one).
std::optional<WinogradInput> winograd_input(const Tensor& source, int begin, int tile, int dilation,
                                            const WinogradScratch& scratch);
// True when `in` holds what a convolution with `w` needs (same tile and dilation, one chunk) and
// `x` is a channel suffix of in.source from a channel `in` can hold; sets `first` to its first channel.
bool winograd_input_serves(const WinogradInput& in, const Tensor& x, const WinogradWeights& w, int& first);
// Transforms source channels [first, first + count) into V: `first` - begin a multiple of 4, and
// `count` a multiple of 4 unless the range ends at the last channel (the padding is zeroed then).
void winograd_transform(Program& program, const std::string& name, const WinogradInput& in, int first, int count);
// out = act(conv3x3(source channels [first, c)) + bias + residual), reading V, where those
// channels must have been transformed; `w` has one chunk (w.cin = c - first).
// `output`: the layout of out and residual.
void conv2d_winograd_transformed(Program& program, const std::string& name, const WinogradInput& in, int first,
                                 const WinogradWeights& w, const Tensor& out, const WinogradScratch& scratch,
                                 Epilogue epilogue = {}, const Tensor* residual = nullptr,
                                 ChannelLayout output = ChannelLayout::Planar);

}  // namespace dytanvo::rt::ops
