// The single-network stages of dytanvo-bench: MiDaS (the depth network) or SegNet's forward_VCN
// alone at its input size, with random weights, timed as the frame pair times it (one submission
// per run), and PyTorch's model from the spec (tests/reference) at the same size and threads as
// its peer (bench/peers/torch_stage.py).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "runtime/context.h"

namespace dytanvo::bench {

struct StageOptions {
  std::string network = "midas";  // "midas" or "vcn"
  int height = 448, width = 576;
  int warmup = 1, runs = 3;
  bool fp16 = false;
  int threads = 1;
  bool peer = false;
  std::string python;
};

// {"ms": [...], "macs", "weight_bytes", "activation_bytes", "shader_ms", "dispatches",
// "torch_ms" (with the peer)}.
nlohmann::json time_stage(rt::Context& ctx, const StageOptions& o);

}  // namespace dytanvo::bench
