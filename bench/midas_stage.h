// The MiDaS stage of dytanvo-bench: the depth network alone at its input size, with random
// weights, timed as the frame pair times it (one submission per frame), and PyTorch's model from
// the spec (tests/reference/midas_ref.py) at the same size and threads as its peer.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "runtime/context.h"

namespace dytanvo::bench {

struct MidasStageOptions {
  int height = 448, width = 576;
  int warmup = 1, runs = 3;
  bool fp16 = false;
  int threads = 1;
  bool peer = false;
  std::string python;
};

// {"ms": [...], "macs", "weight_bytes", "activation_bytes", "torch_ms" (with the peer)}.
nlohmann::json time_midas(rt::Context& ctx, const MidasStageOptions& o);

}  // namespace dytanvo::bench
