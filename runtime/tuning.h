// Device tuning: every choice of shader variant, work shape and convolution path that depends on
// the device rather than on the network. Resolved once when a Context opens its device, from the
// defaults for its kind (CPU drivers such as lavapipe, measured there; GPUs, kept plain until
// measured) and then the DYTANVO_* overrides in the environment. Nothing reads the environment
// while a program is recorded. docs/kernels.md says why each CPU-driver default is what it is.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace dytanvo::rt {

struct DeviceInfo;

// A Winograd tile rule: layers with at least these output pixels and channels take
// `tile_fp32` (fp32 storage) or `tile_fp16`; 0 there means the rule does not apply in that
// precision and the next one is tried. The first rule that applies wins; none: the direct kernel.
struct WinogradRule {
  int min_pixels = 0, min_cin = 0, min_cout = 0;
  int tile_fp32 = 0, tile_fp16 = 0;
};

struct Tuning {
  // Threads of a CPU driver (lavapipe's LP_NUM_THREADS, else one per core); 1 on GPUs.
  uint32_t driver_threads = 1;
  // DYTANVO_HUGE_PAGES: device buffers of 2 MiB and more in host memory advised for transparent
  // huge pages (CPU drivers that import host memory).
  bool huge_pages = true;
  // DYTANVO_CLAIMED_WORK: persistent workgroups claim a dispatch's work at run time (CPU drivers).
  bool claimed_work = false;
  // DYTANVO_WIDE_STORES: the _wide variants (pairs of floats stored as one 64-bit word).
  bool wide_stores = false;
  // DYTANVO_NO_ROW_FETCH unsets it: the Winograd input transform reads planar rows as RGBA texels.
  bool row_fetch = true;
  // DYTANVO_CONV_SHUFFLE: conv2d spreads its weights by subgroup shuffles; unset: where the
  // device supports it on CPU drivers.
  std::optional<bool> conv_shuffle;
  // DYTANVO_CONV_LOCAL: lanes per conv2d workgroup.
  uint32_t conv_local = 64;
  // conv2d's pixels per lane where the map is large enough.
  uint32_t conv_pixels = 2;
  // DYTANVO_CONV_PIX / DYTANVO_CONV_OB: forced pixels per lane / blocks of 8 output channels per
  // invocation (0: chosen per layer). Either also keeps small dispatches as chosen.
  uint32_t forced_conv_pixels = 0, forced_conv_blocks = 0;
  // CPU drivers: blocks of 8 output channels per invocation chosen per layer (GPUs take 1),
  // pixels per lane fitted to the map, and dispatches of few workgroups split into smaller ones.
  bool conv_cpu_work_shapes = false;
  // DYTANVO_WINOGRAD: Winograd convolutions where the rules below pick them.
  bool winograd = false;
  // DYTANVO_WINOGRAD_TILE: 2, 4 or 6 forced wherever Winograd is chosen; 0: per layer.
  int forced_winograd_tile = 0;
  // DYTANVO_WINOGRAD_INTERLEAVE: the Winograd scratch's positions in sets of 1, 2 or 4.
  int winograd_position_group = 1;
  // The tile per layer shape (3x3 stride-1 layers).
  std::vector<WinogradRule> winograd_rules;
  // F(6x6,3x3) replaces F(4x4,3x3) where its GEMM's lane work is at most this fraction of
  // F(4x4)'s: for layers reading a shared input transform, and for all where positions come in
  // sets of more than 1.
  double f6_max_lane_work = 0.92;

  // The defaults for `info`'s kind of device, no environment read.
  static Tuning defaults(const DeviceInfo& info);
  // defaults(info) with every DYTANVO_* variable set in the environment applied.
  static Tuning from_environment(const DeviceInfo& info);
  // One override by its variable's name (the environment's, a benchmark's --versus-env, a
  // test's); a bad value or an unknown name throws RuntimeError naming both.
  void apply(const DeviceInfo& info, const std::string& name, const std::string& value);
  // The Winograd tile for a 3x3 stride-1 layer by its shape, or 0 for the direct kernel (before
  // the F(6x6) upgrade and the forced tile).
  int winograd_tile(int cin, int cout, int out_pixels, bool fp16) const;
  // One "name value" line per setting, for --verbose.
  std::string describe() const;
};

// The variables Tuning::apply takes.
const std::vector<std::string>& tuning_variables();

}  // namespace dytanvo::rt
