// The progress line of `dytanvo run` (pairs done, pairs per second, time left), on a terminal only.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>

namespace dytanvo::app {

using Clock = std::chrono::steady_clock;

inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

class Progress {
 public:
  Progress(bool enabled, std::optional<size_t> total) : enabled_(enabled && isatty(STDERR_FILENO)), total_(total) {}
  void update(size_t pairs_done) {
    if (!enabled_) return;
    const double s = ms_since(start_) / 1000.0, fps = s > 0 ? pairs_done / s : 0;
    std::fprintf(stderr, "\r%zu", pairs_done);
    if (total_ && *total_ > 1) {
      const double eta = fps > 0 ? (double(*total_ - 1) - pairs_done) / fps : 0;
      std::fprintf(stderr, "/%zu pairs  %.2f pairs/s  ETA %.0f s   ", *total_ - 1, fps, eta);
    } else {
      std::fprintf(stderr, " pairs  %.2f pairs/s   ", fps);
    }
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_;
  std::optional<size_t> total_;
  Clock::time_point start_ = Clock::now();
};

}  // namespace dytanvo::app
