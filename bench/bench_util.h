// Small helpers shared by the benchmarks: statistics, the CPU's nominal fp32 peak, and
// running a peer (PyTorch) script whose JSON answer is compared side by side.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace dytanvo::bench {

struct Stats {
  double median = 0, min = 0, max = 0;
};
Stats stats(std::vector<double> values);

// Nominal fp32 peak of `threads` cores from /proc/cpuinfo (MHz × FMA width × 2 FMA units);
// 0 when unknown. Only for reporting a fraction, never asserted.
double nominal_cpu_peak_gflops(int threads, std::string* how);

// Runs `command` with `input` on its standard input and parses its standard output as JSON.
nlohmann::json run_json_command(const std::string& command, const std::string& input);

// Sets LP_NUM_THREADS (lavapipe's worker count) unless the user already did; must run before
// the Vulkan instance is created. Returns the thread count in force.
int configure_lavapipe_threads(int requested);

std::string git_commit();

}  // namespace dytanvo::bench
