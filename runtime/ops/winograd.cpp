#include "runtime/ops/winograd.h"

#include <algorithm>
#include <array>
#include <cstdlib>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocal = 64;

// The kernel transform G (N x 3, N = tile + 2) of F(2x2,3x3), F(4x4,3x3) (points 0, ±1, ±2, ∞)
// and F(6x6,3x3) (0, ±1, ±2, ±1/2, ∞); the data transforms Bᵀ and Aᵀ are in
// winograd_input.comp and winograd_output.comp.
constexpr double kG2[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
constexpr double kG4[6][3] = {{1.0 / 4, 0, 0},
                              {-1.0 / 6, -1.0 / 6, -1.0 / 6},
                              {-1.0 / 6, 1.0 / 6, -1.0 / 6},
                              {1.0 / 24, 1.0 / 12, 1.0 / 6},
                              {1.0 / 24, -1.0 / 12, 1.0 / 6},
                              {0, 0, 1}};
constexpr double kG6[8][3] = {{1, 0, 0},
                              {-2.0 / 9, -2.0 / 9, -2.0 / 9},
                              {-2.0 / 9, 2.0 / 9, -2.0 / 9},
                              {1.0 / 90, 1.0 / 45, 2.0 / 45},
                              {1.0 / 90, -1.0 / 45, 2.0 / 45},
                              {32.0 / 45, 16.0 / 45, 8.0 / 45},
                              {32.0 / 45, -16.0 / 45, 8.0 / 45},
                              {0, 0, 1}};

constexpr int kMaxPositions = 64;

// U = G g Gᵀ in double, rounded once; U[i * N + k].
std::array<float, kMaxPositions> transform_kernel(const float* g, int tile) {
  const int n = tile + 2;
  const double(*G)[3] = tile == 2 ? kG2 : tile == 4 ? kG4 : kG6;
  double t[8][3];
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 3; ++j) t[i][j] = G[i][0] * g[j] + G[i][1] * g[3 + j] + G[i][2] * g[6 + j];
  std::array<float, kMaxPositions> u{};
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) u[i * n + k] = float(t[i][0] * G[k][0] + t[i][1] * G[k][1] + t[i][2] * G[k][2]);
  return u;
}

void check_tile(const std::string& name, int tile) {
  if (tile != 2 && tile != 4 && tile != 6)
    throw RuntimeError(name + ": Winograd output tile must be 2 (F(2x2,3x3)), 4 (F(4x4,3x3)) or 6 (F(6x6,3x3)), not " +
                       std::to_string(tile));
}

// A view of `shape` at element `offset` of a flat scratch tensor.
Tensor flat_view(const Tensor& flat, uint64_t offset, Shape shape, const char* what) {
  if (offset + uint64_t(shape.numel()) > flat.slot()->elements)
    throw RuntimeError(std::string("Winograd scratch '") + flat.name() + "' is too small for the " + what);
  return Tensor(flat.slot(), offset, shape, uint64_t(shape.c) * shape.plane());
}

uint32_t groups_for(uint64_t n, uint32_t per) { return uint32_t((n + per - 1) / per); }

}  // namespace

bool winograd_applies(const Conv2dGeometry& g) {
  return g.kh == 3 && g.kw == 3 && g.stride_h == 1 && g.stride_w == 1 && g.dil_h == g.dil_w && g.pad_h == g.dil_h &&
         g.pad_w == g.dil_w && g.groups == 1;
}

namespace {
// Transform positions of a tile size, (tile + 2)²: the groups of the GEMM.
int positions_of(int tile) { return (tile + 2) * (tile + 2); }

// Tiles along one axis: per sub-lattice, groups of `tile` of its ceil(n / d) samples.
uint32_t tiles_along(int n, int d, int tile) { return uint32_t(d) * uint32_t(((n + d - 1) / d + tile - 1) / tile); }

uint64_t tiles_of(int h, int w, int dilation, int tile) {
  return uint64_t(tiles_along(h, dilation, tile)) * tiles_along(w, dilation, tile);
}
}  // namespace

uint64_t winograd_lane_products(const Context& ctx, int h, int w, int dilation, int tile) {
  return uint64_t(positions_of(tile)) * conv2d_lane_pixels(ctx, tiles_of(h, w, dilation, tile));
}

int winograd_chunk_channels(int h, int w, int cin, int dilation, int tile, uint64_t max_chunk_elements) {
  const uint64_t per_channel = positions_of(tile) * tiles_of(h, w, dilation, tile);
  const uint64_t fit = max_chunk_elements / per_channel;
  if (fit >= uint64_t(cin)) return std::max(cin, 1);
  return int(fit >= 4 ? fit / 4 * 4 : std::max<uint64_t>(fit, 1));  // padded to quads, still fits
}

void WinogradScratchSize::cover(const WinogradScratchSize& other) {
  v = std::max(v, other.v);
  m = std::max(m, other.m);
}

WinogradScratchSize winograd_scratch_size(const WinogradWeights& w, int h, int w_out) {
  const uint64_t per_channel = positions_of(w.tile) * tiles_of(h, w_out, w.dilation, w.tile);
  int widest = 0;
  for (const auto& chunk : w.chunks) widest = std::max(widest, chunk.padded);
  return {per_channel * widest, per_channel * w.cout};
}

WinogradWeights winograd_weights(Program& program, const std::string& name, std::span<const float> weight,
                                 std::span<const float> bias, int cout, int cin, int chunk_channels, int dilation,
                                 int tile) {
  expect_size(name + ".weight", weight.size(), size_t(cout) * cin * 9);
  if (!bias.empty()) expect_size(name + ".bias", bias.size(), size_t(cout));
  if (chunk_channels <= 0) throw RuntimeError(name + ": Winograd chunk must hold at least one channel");
  check_tile(name, tile);
  // F(4x4,3x3)'s transformed input and products are sums with coefficients up to 100; rounded
  // to fp16 they cost 1-2 % of the output's magnitude on the PWC-Net layers (F(2x2,3x3) and
  // the direct kernel: at most 0.11 %), so fp16 programs do not get it, nor F(6x6,3x3) with
  // larger coefficients still.
  if (tile >= 4 && program.storage() == Element::F16)
    throw RuntimeError(name + ": Winograd F(" + std::to_string(tile) + "x" + std::to_string(tile) +
                       ",3x3) is too inaccurate with fp16 storage (F(4x4,3x3): errors of 1-2 % of the "
                       "output); use F(2x2,3x3) or the direct kernel");
  const int positions = positions_of(tile);
  std::vector<std::array<float, kMaxPositions>> u(size_t(cout) * cin);
  for (size_t i = 0; i < u.size(); ++i) u[i] = transform_kernel(weight.data() + i * 9, tile);

  WinogradWeights w;
  w.cout = cout;
  w.cin = cin;
  w.dilation = dilation;
  w.tile = tile;
  for (int begin = 0; begin < cin; begin += chunk_channels) {
    const int n = std::min(chunk_channels, cin - begin), padded = quad_padded(n);
    // Group k of the 1x1 convolution multiplies position k: weight[(k*cout + co)][ci], zero for
    // the padding channels.
    std::vector<float> gemm(size_t(positions) * cout * padded, 0.0f);
    for (int k = 0; k < positions; ++k)
      for (int co = 0; co < cout; ++co)
        for (int ci = 0; ci < n; ++ci) gemm[(size_t(k) * cout + co) * padded + ci] = u[size_t(co) * cin + begin + ci][k];
    auto g = Conv2dGeometry::square(1, 1, 0, 1, positions);
    w.chunks.push_back({begin, n, padded,
                        conv2d_weights(program, name + ".winograd" + std::to_string(begin), gemm, {}, positions * cout,
                                       positions * padded, g)});
  }
  w.bias = bias_constant(program, name, bias);
  return w;
}

// Tuning::winograd_position_group: sets of 4 on CPU drivers (why: docs/kernels.md, "Transform
// positions interleaved in sets of 4").
int winograd_position_group(const Context& context) { return context.tuning().winograd_position_group; }

WinogradScratch make_winograd_scratch(Program& program, const WinogradScratchSize& size) {
  return make_winograd_scratch(program, size, winograd_position_group(program.context()));
}

namespace {
void check_position_group(int position_group) {
  if (!(position_group == 1 || position_group == 2 || position_group == 4))
    throw RuntimeError("Winograd scratch: positions in sets of " + std::to_string(position_group) +
                       ", not 1, 2 or 4");
}
}  // namespace

WinogradScratch make_winograd_scratch(Program& program, const WinogradScratchSize& size, int position_group) {
  check_position_group(position_group);
  return {program.dedicated({1, 1, 1, int(size.v)}, "winograd.V"), program.dedicated({1, 1, 1, int(size.m)}, "winograd.M"),
          position_group};
}

WinogradScratch shared_winograd_scratch(Program& program, const WinogradScratchSize& size, int position_group) {
  check_position_group(position_group);
  return {program.shared_scratch({1, 1, 1, int(size.v)}, "winograd.V"),
          program.shared_scratch({1, 1, 1, int(size.m)}, "winograd.M"), position_group};
}

namespace {

// How one convolution's output is cut into tiles.
struct Tiling {
  int tile, dilation, positions;
  uint64_t tiles;
  uint32_t tiles_w;
};
Tiling tiling_of(int h, int w, int tile, int dilation) {
  return {tile, dilation, positions_of(tile), tiles_of(h, w, dilation, tile), tiles_along(w, dilation, tile)};
}

// F(6x6,3x3) has its own variant of each transform (see shaders/CMakeLists.txt).
std::string transform_shader(const char* shader, int tile) { return tile == 6 ? std::string(shader) + "_f6" : shader; }

// The part of V (positions interleaved in sets of `group`) that channels [first_v, first_v +
// channels) of every position occupy, `stride` channels per position: from that channel of the
// first set to its end in the last, as planes of tiles.
Tensor transformed_view(const Tensor& v, int group, int first_v, int stride, int channels, const Tiling& t) {
  return flat_view(v, uint64_t(group) * first_v * t.tiles,
                   {1, (t.positions - group) * stride + group * channels, 1, int(t.tiles)}, "transformed input");
}

// The RGBA texels that cover a tile row of a planar input from any offset in the first
// (winograd_input.comp's ROW_TEXELS), or 0 where the row's N one-element gathers are no more
// fetches (dilation 4 and more) or the input does not start on a texel. Tuning::row_fetch off
// keeps the gathers, for comparison.
uint32_t texels_per_row(const Context& ctx, const Tensor& src, const Tiling& t) {
  if (!ctx.tuning().row_fetch) return 0;
  const int n = t.tile + 2, texels = ((n - 1) * t.dilation + 7) / 4;
  return texels < n && texels <= 5 && src.offset_in_slot() % 4 == 0 ? uint32_t(texels) : 0u;
}

// The transforms' _wide variants (CPU drivers) claim their work per subgroup (shaders/claimed_work.glsl).
// Their loops have constant bounds, which NIR unrolls; the bound allows for a few that it keeps.
void claim_where_wide(Dispatch& d) {
  d.claimable = d.shader.ends_with("_wide");
  d.claim_subgroups = true;
  d.loop_iterations = 16;
}

// V = Bᵀ d B for the channels of `src`, into V's channels from `first_v` on, `stride` channels
// per position; `padded` channels are written, those past src's as zeros.
void record_input_transform(Program& program, const std::string& name, const Tensor& src, const Tensor& v,
                            int group, int first_v, int stride, int padded, const Tiling& t,
                            ChannelLayout layout = ChannelLayout::Planar) {
  const bool quads = layout == ChannelLayout::ChannelQuads;
  if (quads && (src.c() % 4 != 0 || src.offset_in_slot() % 4 != 0))
    throw RuntimeError(name + ": an input in channel quads needs a multiple of 4 channels (not " +
                       std::to_string(src.c()) + ") from a quad boundary");
  const Tensor at = transformed_view(v, group, first_v, stride, padded, t);
  Dispatch in;
  in.name = name;
  // The wide variant stores two positions' texels at once: adjacent in sets of an even size.
  const std::string shader = transform_shader("winograd_input", t.tile);
  in.shader = group % 2 == 0 && at.offset_in_slot() % 8 == 0 ? with_wide_stores(program, shader) : shader;
  in.local_size = {kLocal, 1, 1};
  const uint32_t row_texels = quads ? 0u : texels_per_row(program.context(), src, t);
  in.constants = {uint32_t(t.tile), quads ? 1u : 0u, uint32_t(group), row_texels, uint32_t(t.dilation)};
  in.bindings = {{at, true}, {src, false, true, quads || row_texels ? 4 : 1}};
  in.push = {uint32_t(src.h()), uint32_t(src.w()), t.tiles_w, uint32_t(t.tiles), uint32_t(src.c()),
             uint32_t(stride), uint32_t(t.dilation)};
  if (at.offset_in_slot() % 4 != 0 || stride % 4 != 0 || padded % 4 != 0)
    throw RuntimeError(name + ": the transformed input is written in channel quads, so its offset (" +
                       std::to_string(at.offset_in_slot()) + "), stride (" + std::to_string(stride) +
                       ") and padded channel count (" + std::to_string(padded) + ") must be multiples of 4");
  in.groups = {groups_for(t.tiles, kLocal), uint32_t(padded / 4), 1};
  claim_where_wide(in);
  program.add(std::move(in));
}

// Products in channel quads (one 4-channel store per pixel, see conv2d.comp) when the output
// channels fill whole quads; the 2-output flow predictors keep them planar.
bool products_in_quads(int cout) { return cout % 4 == 0; }

// The products of every position: `gemm` (one chunk of padded channels) times V's channels
// [first_v, first_v + padded) of each position, `stride` channels apart; summed into m when
// `accumulate` (a later chunk).
void record_products(Program& program, const std::string& name, const Tensor& v, int group, int first_v, int stride,
                     const WinogradWeights::Chunk& chunk, const Tensor& m, bool accumulate, const Tiling& t) {
  const Tensor x = transformed_view(v, group, first_v, stride, chunk.padded, t);
  const bool quads = products_in_quads(chunk.gemm.cout / t.positions);
  const Conv2dLayout layout{ChannelLayout::ChannelQuads, stride,
                            quads ? ChannelLayout::ChannelQuads : ChannelLayout::Planar, group};
  conv2d(program, name, x, chunk.gemm, m, {}, accumulate ? &m : nullptr, layout);
}

// Whether the output transform may write each tile row with wide stores, one 4-wide store per
// F(4x4) row or three 2-wide ones per F(6x6) row: rows of adjacent outputs (no dilation) starting
// on a multiple of 4 (of 2), in output and residual alike. The element offsets are known only
// after finalize(); slots start 64-byte aligned, so the views' offsets in their slots decide.
bool row_stores(const Tensor& out, const Tensor* residual, const Tiling& t) {
  const int width = t.tile == 4 ? 4 : t.tile == 6 ? 2 : 0;
  auto aligned = [&](const Tensor& v) { return v.offset_in_slot() % width == 0 && v.w() % width == 0; };
  return width && t.dilation == 1 && aligned(out) && (!residual || aligned(*residual));
}

// out = act(Aᵀ M A + bias + residual); M's positions interleaved in sets of `group` where it is
// in channel quads (as the GEMM writes it then).
void record_output_transform(Program& program, const std::string& name, const Tensor& m, int group,
                             const WinogradWeights& w, const Tensor& out, Epilogue epilogue, const Tensor* residual,
                             const Tiling& t, ChannelLayout layout) {
  Dispatch o;
  o.name = name;
  o.shader = with_wide_stores(program, transform_shader("winograd_output", t.tile));
  o.local_size = {kLocal, 1, 1};
  const bool quads = products_in_quads(w.cout);  // then 4 output channels per invocation
  const bool out_quads = layout == ChannelLayout::ChannelQuads;
  auto on_quad = [](const Tensor& v) { return v.offset_in_slot() % 4 == 0; };
  if (out_quads && (!quads || !on_quad(out) || (residual && !on_quad(*residual))))
    throw RuntimeError(name + ": an output in channel quads needs a multiple of 4 output channels (not " +
                       std::to_string(w.cout) + "), and output and residual starting on a quad");
  o.constants = {uint32_t(t.tile), quads ? 1u : 0u, !out_quads && row_stores(out, residual, t) ? 1u : 0u,
                 w.bias ? 1u : 0u, residual ? 1u : 0u, out_quads ? 1u : 0u, quads ? uint32_t(group) : 1u,
                 uint32_t(epilogue.act)};
  o.bindings = {{out, true}, {m, false, true, quads ? 4 : 1}, {w.bias ? *w.bias : m, false},
                {residual ? *residual : m, false}};
  o.push = {uint32_t(out.h()), uint32_t(out.w()), t.tiles_w, uint32_t(t.tiles), uint32_t(w.cout),
            f32_bits(epilogue.slope), uint32_t(t.dilation)};
  o.groups = {groups_for(t.tiles, kLocal), uint32_t(quads ? w.cout / 4 : w.cout), 1};
  claim_where_wide(o);
  program.add(std::move(o));
}

void check_output(const std::string& name, const Tensor& x, const WinogradWeights& w, const Tensor& out,
                  const Tensor* residual) {
  expect_channels(name, "input", x, w.cin);
  const Shape want{x.n(), w.cout, x.h(), x.w()};
  expect_shape(name, "output", out, want);
  if (residual) expect_shape(name, "residual", *residual, want);
  if (x.n() != 1) throw RuntimeError(name + ": the Winograd convolution takes batch 1");
}

}  // namespace

void conv2d_winograd(Program& program, const std::string& name, const Tensor& x, const WinogradWeights& w,
                     const Tensor& out, const WinogradScratch& scratch, Epilogue epilogue, const Tensor* residual,
                     const WinogradLayout& layout) {
  check_output(name, x, w, out, residual);
  const Tiling t = tiling_of(x.h(), x.w(), w.tile, w.dilation);
  const Tensor m = flat_view(scratch.m, 0, {1, t.positions * w.cout, 1, int(t.tiles)}, "products");
  for (size_t c = 0; c < w.chunks.size(); ++c) {
    const auto& chunk = w.chunks[c];
    const std::string index = std::to_string(c);
    record_input_transform(program, name + ".winograd_in" + index, x.channels(chunk.begin, chunk.channels), scratch.v,
                           scratch.position_group, 0, chunk.padded, chunk.padded, t, layout.input);
    // The N² products, summed over this chunk's channels and added to the earlier chunks'.
    record_products(program, name + ".winograd_gemm" + index, scratch.v, scratch.position_group, 0, chunk.padded,
                    chunk, m, c > 0, t);
  }
  record_output_transform(program, name + ".winograd_out", m, scratch.position_group, w, out, epilogue, residual, t,
                          layout.output);
}

std::optional<WinogradInput> winograd_input(const Tensor& source, int begin, int tile, int dilation,
                                            const WinogradScratch& scratch) {
  check_tile(source.name(), tile);
  if (source.n() != 1) throw RuntimeError(source.name() + ": a shared Winograd input takes batch 1");
  if (begin < 0 || begin >= source.c())
    throw RuntimeError(source.name() + ": shared Winograd input from channel " + std::to_string(begin) +
                       " of " + std::to_string(source.c()));
  WinogradInput in{source, begin, tile, dilation, scratch.v, scratch.position_group};
  const Tiling t = tiling_of(source.h(), source.w(), tile, dilation);
  if (uint64_t(t.positions) * in.padded() * t.tiles > scratch.v.slot()->elements) return std::nullopt;
  return in;
}

bool winograd_input_serves(const WinogradInput& in, const Tensor& x, const WinogradWeights& w, int& first) {
  if (w.tile != in.tile || w.dilation != in.dilation || w.chunks.size() != 1) return false;
  const Tensor& s = in.source;
  if (x.slot() != s.slot() || x.n() != 1 || x.h() != s.h() || x.w() != s.w()) return false;
  const uint64_t plane = s.shape().plane();
  if (x.offset_in_slot() < s.offset_in_slot() || (x.offset_in_slot() - s.offset_in_slot()) % plane != 0) return false;
  const uint64_t channel = (x.offset_in_slot() - s.offset_in_slot()) / plane;
  if (channel < uint64_t(in.begin) || channel + x.c() != uint64_t(s.c()) || (channel - in.begin) % 4 != 0) return false;
  first = int(channel);
  return true;
}

void winograd_transform(Program& program, const std::string& name, const WinogradInput& in, int first, int count) {
  const int end = first + count;
  if (first < in.begin || count <= 0 || end > in.source.c() || (first - in.begin) % 4 != 0 ||
      (count % 4 != 0 && end != in.source.c()))
    throw RuntimeError(name + ": cannot transform channels [" + std::to_string(first) + ", " + std::to_string(end) +
                       ") of a shared Winograd input from channel " + std::to_string(in.begin) + " of " +
                       std::to_string(in.source.c()));
  const Tiling t = tiling_of(in.source.h(), in.source.w(), in.tile, in.dilation);
  record_input_transform(program, name, in.source.channels(first, count), in.v, in.position_group, first - in.begin,
                         in.padded(), quad_padded(count), t);
}

void conv2d_winograd_transformed(Program& program, const std::string& name, const WinogradInput& in, int first,
                                 const WinogradWeights& w, const Tensor& out, const WinogradScratch& scratch,
                                 Epilogue epilogue, const Tensor* residual, ChannelLayout output) {
  const Tensor x = in.source.channels(first, in.source.c() - first);
  check_output(name, x, w, out, residual);
  int served = -1;
  if (!winograd_input_serves(in, x, w, served))
    throw RuntimeError(name + ": the shared Winograd input does not hold channels [" + std::to_string(first) + ", " +
                       std::to_string(in.source.c()) + ") for this convolution");
  const Tiling t = tiling_of(x.h(), x.w(), w.tile, w.dilation);
  const Tensor m = flat_view(scratch.m, 0, {1, t.positions * w.cout, 1, int(t.tiles)}, "products");
  record_products(program, name + ".winograd_gemm", in.v, in.position_group, first - in.begin, in.padded(),
                  w.chunks[0], m, false, t);
  record_output_transform(program, name + ".winograd_out", m, in.position_group, w, out, epilogue, residual, t,
                          output);
}

}  // namespace dytanvo::rt::ops
