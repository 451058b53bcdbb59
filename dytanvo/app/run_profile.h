// --profile of `dytanvo run`: per-stage wall and device times over the run, the costliest
// dispatches and the time per shader variant, as medians per frame pair.
#pragma once

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "runtime/program.h"

namespace dytanvo::app {

// Per-stage wall and device times over the run, for --profile.
class RunProfile {
 public:
  void add(const std::string& stage, double ms) {
    auto& v = stages_[stage];
    if (v.empty()) order_.push_back(stage);
    v.push_back(ms);
  }
  // One pair's device time per dispatch. The table shows medians over the pairs: the first pair's
  // times include one-time costs (lavapipe compiles a shader variant on its first dispatch), which
  // a sum over a short run would charge to whichever dispatches came first.
  void add_pair_dispatches(const std::vector<rt::DispatchTiming>& times) {
    std::map<std::string, double> pair;
    std::map<std::string, std::pair<double, size_t>> per_shader;  // ms and dispatches
    for (const auto& d : times) {
      pair[d.name] += d.ms;
      auto& [ms, count] = per_shader[d.shader];
      ms += d.ms, ++count;
    }
    for (const auto& [name, ms] : pair) dispatch_ms_[name].push_back(ms);
    for (const auto& [shader, totals] : per_shader) {
      shader_ms_[shader].push_back(totals.first);
      shader_dispatches_[shader] = totals.second;
    }
  }
  // The same medians summed per kernel variant: where a pair's time goes by kind of work.
  void print_shaders() const {
    double total = 0;
    const auto rows = by_median(shader_ms_, total);
    std::fprintf(stderr, "\n%-40s %12s %7s %11s   (median device time per frame pair)\n", "shader", "ms", "share",
                 "dispatches");
    for (const auto& [ms, shader] : rows)
      std::fprintf(stderr, "%-40s %12.1f %6.1f%% %11zu\n", shader.c_str(), ms, 100 * ms / total,
                   shader_dispatches_.at(shader));
  }
  void print_top_dispatches(size_t count) const {
    double total = 0;
    const auto rows = by_median(dispatch_ms_, total);
    std::fprintf(stderr, "\n%-40s %12s %7s   (median device time per frame pair)\n", "dispatch", "ms", "share");
    for (size_t i = 0; i < std::min(count, rows.size()); ++i)
      std::fprintf(stderr, "%-40s %12.1f %6.1f%%\n", rows[i].second.c_str(), rows[i].first, 100 * rows[i].first / total);
  }

  void print() const {
    std::fprintf(stderr, "\n%-28s %10s %10s %10s %6s\n", "stage", "median ms", "min ms", "max ms", "n");
    for (const auto& name : order_) {
      const auto& v = stages_.at(name);
      std::fprintf(stderr, "%-28s %10.2f %10.2f %10.2f %6zu\n", name.c_str(), median(v),
                   *std::min_element(v.begin(), v.end()), *std::max_element(v.begin(), v.end()), v.size());
    }
  }

 private:
  static double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
  // (median, name) of each entry, costliest first; `total` gets the medians' sum.
  static std::vector<std::pair<double, std::string>> by_median(const std::map<std::string, std::vector<double>>& times,
                                                               double& total) {
    std::vector<std::pair<double, std::string>> rows;
    total = 0;
    for (const auto& [name, v] : times) {
      rows.push_back({median(v), name});
      total += rows.back().first;
    }
    std::sort(rows.rbegin(), rows.rend());
    return rows;
  }
  std::map<std::string, std::vector<double>> dispatch_ms_;
  std::map<std::string, std::vector<double>> shader_ms_;
  std::map<std::string, size_t> shader_dispatches_;  // per pair
  std::map<std::string, std::vector<double>> stages_;
  std::vector<std::string> order_;
};

}  // namespace dytanvo::app
