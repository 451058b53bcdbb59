// The CPU's fp32 throughput, measured: the ceiling that conv-bench's GFLOP/s are a fraction of.
#pragma once

#include <string>

namespace dytanvo::bench {

struct CpuPeak {
  double fma_gflops = 0;      // widest fused multiply-add the CPU has, all threads at once
  std::string fma_kind;       // e.g. "16-lane FMA (AVX-512)"
  double mul_add8_gflops = 0;  // 8-lane multiply, then add: the code lavapipe emits (it lowers ffma)
};

// Runs 16 independent chains of register-only vector multiply-adds on `threads` threads at once
// (about 0.1 s per kind, best of 2). Zero where the CPU lacks the instructions or is not x86-64.
CpuPeak measure_cpu_peak(int threads);

}  // namespace dytanvo::bench
