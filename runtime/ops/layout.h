// How a tensor's elements are ordered, for the ops that can read or write more than NCHW.
#pragma once

namespace dytanvo::rt::ops {

// Planar: NCHW. ChannelQuads: each group of 4 channels interleaved per pixel, [n][c/4][h][w][4],
// so that one RGBA texel fetch or one 4-wide store moves 4 channels of a pixel (on lavapipe a
// per-lane RGBA fetch costs about as much as one R32F gather, and a store is one loop over the
// lanes whatever its width, plus a bounds check per scalar). Used between the Winograd
// stages (the GEMM reads its input so and writes its products so) and from the decoder's warp
// to its correlation.
enum class ChannelLayout { Planar, ChannelQuads };

}  // namespace dytanvo::rt::ops
