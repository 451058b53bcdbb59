#include "cpu_peak.h"

#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

// Built with -ffp-contract=off (bench/CMakeLists.txt): otherwise the compiler fuses the
// multiply-then-add kernel into FMAs, which is exactly what lavapipe's code does not do.
namespace dytanvo::bench {
namespace {

constexpr long kIterations = 20'000'000;
constexpr int kChains = 16;  // independent accumulators: enough to hide each operation's latency
volatile float g_scale = 0.999999f, g_offset = 1e-6f;  // volatile: the compiler cannot fold them

#define DYTANVO_CHAINS(X) X(0) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11) X(12) X(13) X(14) X(15)

// One kernel: `kChains` vectors of type T updated by STEP(a) `kIterations` times; returns a
// value depending on all of them, so that none is optimised away.
#define DYTANVO_PEAK_KERNEL(name, isa, T, set1, STEP)                        \
  __attribute__((target(isa))) float name() {                               \
    const T b = set1(g_scale), c = set1(g_offset);                          \
    DYTANVO_CHAINS(DYTANVO_DECLARE_##T)                                     \
    for (long k = 0; k < kIterations; ++k) { DYTANVO_CHAINS(STEP) }          \
    float sum = 0;                                                          \
    DYTANVO_CHAINS(DYTANVO_SUM)                                             \
    return sum;                                                             \
  }
#define DYTANVO_DECLARE___m512(i) __m512 a##i = _mm512_set1_ps(float(i));
#define DYTANVO_DECLARE___m256(i) __m256 a##i = _mm256_set1_ps(float(i));
#define DYTANVO_SUM(i) sum += reinterpret_cast<const float*>(&a##i)[0];
#define DYTANVO_FMA512(i) a##i = _mm512_fmadd_ps(a##i, b, c);
#define DYTANVO_FMA256(i) a##i = _mm256_fmadd_ps(a##i, b, c);
#define DYTANVO_MULADD256(i) a##i = _mm256_add_ps(_mm256_mul_ps(a##i, b), c);

#if defined(__x86_64__)
DYTANVO_PEAK_KERNEL(fma16, "avx512f", __m512, _mm512_set1_ps, DYTANVO_FMA512)
DYTANVO_PEAK_KERNEL(fma8, "avx2,fma", __m256, _mm256_set1_ps, DYTANVO_FMA256)
DYTANVO_PEAK_KERNEL(mul_add8, "avx", __m256, _mm256_set1_ps, DYTANVO_MULADD256)
#endif

// GFLOP/s of `kernel` (2 FLOP per lane and step) on `threads` threads at once, best of 2.
double gflops(float (*kernel)(), int lanes, int threads) {
  double best = 0;
  for (int round = 0; round < 2; ++round) {
    std::vector<std::thread> workers;
    std::vector<float> sink(threads);
    const auto t0 = std::chrono::steady_clock::now();
    for (int t = 0; t < threads; ++t) workers.emplace_back([&, t] { sink[t] = kernel(); });
    for (auto& w : workers) w.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, double(threads) * kIterations * kChains * lanes * 2 / s * 1e-9);
  }
  return best;
}

}  // namespace

CpuPeak measure_cpu_peak(int threads) {
  CpuPeak peak;
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) {
    peak.fma_gflops = gflops(fma16, 16, threads);
    peak.fma_kind = "16-lane FMA (AVX-512)";
  } else if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    peak.fma_gflops = gflops(fma8, 8, threads);
    peak.fma_kind = "8-lane FMA (AVX2)";
  }
  if (__builtin_cpu_supports("avx")) peak.mul_add8_gflops = gflops(mul_add8, 8, threads);
#endif
  return peak;
}

}  // namespace dytanvo::bench
