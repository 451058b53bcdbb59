// dytanvo-bench --loop: the whole DytanVO frame pair (matching, VCN and MiDaS once, then N pose
// passes with the segmentation between them) for several pass counts, with random weights of all
// four networks on synthetic raw frames, timed per stage as `dytanvo run --profile` times them;
// PyTorch's pipeline written from the spec (tests/reference/dytanvo_ref.py, via
// bench/peers/torch_loop.py) at the same sizes and threads as its peer.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "runtime/context.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo::bench {

struct LoopOptions {
  int raw_height = 480, raw_width = 640;  // raw frames (segmentation at ceil64(1.2x))
  int height = 448, width = 640;          // VO network input
  std::vector<int> iterations{1, 2, 3};
  int warmup = 1, pairs = 2;
  int threads = 1;
  bool peer = false;
  std::string python;
};

// Per pass count: {"iterations", "pair_ms" (median wall), "stages": {name: median device ms},
// "device_bytes", "arena_bytes", "scratch_bytes", "weight_bytes", "torch" (with the peer:
// {"pair_ms", "matching_ms", "vcn_ms", "midas_ms", "loop_ms"})}.
nlohmann::json time_loop(rt::Context& ctx, const weights::WeightStore& flow, const weights::WeightStore& pose,
                         const LoopOptions& o);

}  // namespace dytanvo::bench
