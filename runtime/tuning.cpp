#include "runtime/tuning.h"

#include <cstdlib>
#include <sstream>

#include "runtime/context.h"
#include "runtime/error.h"

namespace dytanvo::rt {
namespace {

// Tile rules measured per PWC-Net layer with dytanvo-conv-bench on lavapipe (2 threads) against
// the direct kernel (docs/kernels.md, "Winograd tiles"). fp16 programs take F(2x2,3x3) where
// F(4x4,3x3)'s transformed values would lose too much, and the direct kernel on narrow layers.
std::vector<WinogradRule> cpu_winograd_rules() {
  return {
      {256, 64, 64, 4, 2},    // wide layers from 16x16 maps
      {256, 256, 32, 4, 2},   // 32 outputs from 256 inputs and more
      {1024, 16, 16, 4, 0},   // the pyramid's narrow layers on large maps
      {4096, 32, 1, 4, 0},    // narrow outputs (the flow predictors) on the largest maps
  };
}
// GPUs run the direct kernel unless DYTANVO_WINOGRAD=1; these are the lavapipe rules as they
// stood before CPU-only measurements, a starting point for measuring on GPUs.
std::vector<WinogradRule> gpu_winograd_rules() {
  return {
      {1024, 64, 64, 4, 2},
      {1024, 256, 32, 4, 2},
      {1024, 16, 16, 4, 0},
      {256, 64, 64, 2, 2},
  };
}

bool parse_switch(const std::string& name, const std::string& value) {
  if (value == "0") return false;
  if (value == "1") return true;
  throw RuntimeError(name + " must be 0 or 1, not '" + value + "'");
}

uint32_t parse_count(const std::string& name, const std::string& value, uint32_t max) {
  char* end = nullptr;
  const long v = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || v < 1 || v > long(max))
    throw RuntimeError(name + " must be a whole number from 1 to " + std::to_string(max) + ", not '" + value + "'");
  return uint32_t(v);
}

int parse_choice(const std::string& name, const std::string& value, std::initializer_list<int> allowed) {
  std::string list;
  for (int a : allowed) {
    if (value == std::to_string(a)) return a;
    list += (list.empty() ? "" : ", ") + std::to_string(a);
  }
  throw RuntimeError(name + " must be one of " + list + ", not '" + value + "'");
}

}  // namespace

const std::vector<std::string>& tuning_variables() {
  static const std::vector<std::string> names = {
      "DYTANVO_HUGE_PAGES", "DYTANVO_CLAIMED_WORK",  "DYTANVO_WIDE_STORES", "DYTANVO_NO_ROW_FETCH",
      "DYTANVO_CONV_SHUFFLE", "DYTANVO_CONV_LOCAL", "DYTANVO_CONV_PIX",   "DYTANVO_CONV_OB",
      "DYTANVO_WINOGRAD",   "DYTANVO_WINOGRAD_TILE", "DYTANVO_WINOGRAD_INTERLEAVE"};
  return names;
}

Tuning Tuning::defaults(const DeviceInfo& info) {
  Tuning t;
  const bool cpu = info.is_cpu();
  t.driver_threads = cpu ? cpu_driver_threads() : 1;
  t.huge_pages = true;
  t.claimed_work = cpu && info.subgroup_ballot;
  t.wide_stores = cpu && info.shader_int64 && info.subgroup_ballot;
  t.conv_local = cpu ? 8 : 64;
  t.conv_pixels = cpu ? 12 : 2;
  t.conv_cpu_work_shapes = cpu;
  t.winograd = cpu;
  t.winograd_position_group = cpu ? 4 : 1;
  t.winograd_rules = cpu ? cpu_winograd_rules() : gpu_winograd_rules();
  return t;
}

Tuning Tuning::from_environment(const DeviceInfo& info) {
  Tuning t = defaults(info);
  for (const std::string& name : tuning_variables())
    if (const char* v = std::getenv(name.c_str()); v && *v) t.apply(info, name, v);
  return t;
}

void Tuning::apply(const DeviceInfo& info, const std::string& name, const std::string& value) {
  if (name == "DYTANVO_HUGE_PAGES") {
    huge_pages = parse_switch(name, value);
  } else if (name == "DYTANVO_CLAIMED_WORK") {
    claimed_work = parse_switch(name, value) && info.is_cpu() && info.subgroup_ballot;
  } else if (name == "DYTANVO_WIDE_STORES") {
    const bool wanted = parse_switch(name, value);
    if (wanted && !(info.shader_int64 && info.subgroup_ballot))
      throw RuntimeError(name + "=1: device " + info.name + " lacks shaderInt64 or subgroup ballot");
    wide_stores = wanted;
  } else if (name == "DYTANVO_NO_ROW_FETCH") {
    row_fetch = false;  // set at all: the gathers
  } else if (name == "DYTANVO_CONV_SHUFFLE") {
    conv_shuffle = parse_switch(name, value);
  } else if (name == "DYTANVO_CONV_LOCAL") {
    conv_local = parse_count(name, value, 1024);
  } else if (name == "DYTANVO_CONV_PIX") {
    forced_conv_pixels = parse_count(name, value, 16);
  } else if (name == "DYTANVO_CONV_OB") {
    forced_conv_blocks = parse_count(name, value, 4);
  } else if (name == "DYTANVO_WINOGRAD") {
    winograd = value != "0";
  } else if (name == "DYTANVO_WINOGRAD_TILE") {
    forced_winograd_tile = parse_choice(name, value, {2, 4, 6});
  } else if (name == "DYTANVO_WINOGRAD_INTERLEAVE") {
    winograd_position_group = parse_choice(name, value, {1, 2, 4});
  } else {
    throw RuntimeError("unknown tuning variable '" + name + "' (known: DYTANVO_HUGE_PAGES, DYTANVO_CLAIMED_WORK, ...; " +
                       "see the README's tuning table)");
  }
}

int Tuning::winograd_tile(int cin, int cout, int out_pixels, bool fp16) const {
  for (const WinogradRule& r : winograd_rules) {
    const int tile = fp16 ? r.tile_fp16 : r.tile_fp32;
    if (tile && out_pixels >= r.min_pixels && cin >= r.min_cin && cout >= r.min_cout) return tile;
  }
  return 0;
}

std::string Tuning::describe() const {
  std::ostringstream s;
  auto flag = [](bool b) { return b ? "on" : "off"; };
  s << "driver threads " << driver_threads << "\n"
    << "huge pages (DYTANVO_HUGE_PAGES) " << flag(huge_pages) << "\n"
    << "claimed work (DYTANVO_CLAIMED_WORK) " << flag(claimed_work) << "\n"
    << "wide stores (DYTANVO_WIDE_STORES) " << flag(wide_stores) << "\n"
    << "Winograd row fetch (DYTANVO_NO_ROW_FETCH unset) " << flag(row_fetch) << "\n"
    << "conv2d weight shuffles (DYTANVO_CONV_SHUFFLE) "
    << (conv_shuffle ? flag(*conv_shuffle) : conv_cpu_work_shapes ? "where supported" : "off") << "\n"
    << "conv2d lanes per workgroup (DYTANVO_CONV_LOCAL) " << conv_local << "\n"
    << "conv2d pixels per lane (DYTANVO_CONV_PIX) "
    << (forced_conv_pixels ? std::to_string(forced_conv_pixels) : std::to_string(conv_pixels) + ", fitted per map")
    << "\n"
    << "conv2d output blocks (DYTANVO_CONV_OB) "
    << (forced_conv_blocks ? std::to_string(forced_conv_blocks) : conv_cpu_work_shapes ? "per layer" : "1") << "\n"
    << "Winograd (DYTANVO_WINOGRAD) " << flag(winograd) << "\n"
    << "Winograd tile (DYTANVO_WINOGRAD_TILE) "
    << (forced_winograd_tile ? std::to_string(forced_winograd_tile) : "per layer") << "\n"
    << "Winograd positions per set (DYTANVO_WINOGRAD_INTERLEAVE) " << winograd_position_group << "\n"
    << "Winograd tile rules (min pixels, cin, cout -> fp32 tile, fp16 tile):";
  for (const WinogradRule& r : winograd_rules)
    s << " [" << r.min_pixels << ", " << r.min_cin << ", " << r.min_cout << " -> " << r.tile_fp32 << ", " << r.tile_fp16
      << "]";
  s << "\nF(6x6,3x3) where its lane work is at most " << f6_max_lane_work << " of F(4x4,3x3)'s\n";
  return s.str();
}

}  // namespace dytanvo::rt
