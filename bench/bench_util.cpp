#include "bench_util.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <thread>

#include <unistd.h>

namespace dytanvo::bench {

Stats stats(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {median, v.front(), v.back()};
}

double nominal_cpu_peak_gflops(int threads, std::string* how) {
  std::ifstream in("/proc/cpuinfo");
  double mhz = 0;
  bool avx512 = false, avx2 = false, fma = false;
  for (std::string line; std::getline(in, line);) {
    if (mhz == 0 && line.rfind("cpu MHz", 0) == 0) mhz = std::atof(line.substr(line.find(':') + 1).c_str());
    if (line.rfind("flags", 0) == 0) {
      avx512 = line.find(" avx512f") != std::string::npos;
      avx2 = line.find(" avx2") != std::string::npos;
      fma = line.find(" fma") != std::string::npos;
    }
  }
  const int lanes = avx512 ? 16 : (avx2 ? 8 : 4);
  const double flops_per_cycle = lanes * 2.0 /*FMA*/ * (fma ? 2.0 : 0.5) /*ports*/;
  if (how)
    *how = std::to_string(threads) + " cores x " + std::to_string(int(mhz)) + " MHz x " +
           std::to_string(int(flops_per_cycle)) + " FLOP/cycle (" + (avx512 ? "AVX-512" : avx2 ? "AVX2" : "SSE") +
           ", 2 FMA units assumed)";
  return mhz * 1e-3 * flops_per_cycle * threads;
}

nlohmann::json run_json_command(const std::string& command, const std::string& input) {
  char path[] = "/tmp/dytanvo-bench-XXXXXX";
  int fd = mkstemp(path);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for the peer's input");
  if (write(fd, input.data(), input.size()) != static_cast<ssize_t>(input.size())) {
    close(fd);
    throw std::runtime_error("cannot write the peer's input");
  }
  close(fd);
  const std::string full = command + " < " + path;
  FILE* pipe = popen(full.c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot run peer: " + command);
  std::string out;
  std::array<char, 4096> buf{};
  for (size_t n; (n = fread(buf.data(), 1, buf.size(), pipe)) > 0;) out.append(buf.data(), n);
  const int rc = pclose(pipe);
  unlink(path);
  if (rc != 0) throw std::runtime_error("peer exited with status " + std::to_string(rc) + ": " + command);
  auto j = nlohmann::json::parse(out, nullptr, false);
  if (j.is_discarded()) throw std::runtime_error("peer printed no JSON: " + command);
  return j;
}

int configure_lavapipe_threads(int requested) {
  if (const char* set = std::getenv("LP_NUM_THREADS"); set && *set) return std::atoi(set);
  const int n = requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  setenv("LP_NUM_THREADS", std::to_string(n).c_str(), 1);
  return n;
}

std::string git_commit() {
  // Asked at run time, so a rebuilt binary never reports the commit it was configured at.
  FILE* pipe = popen("git -C '" DYTANVO_SOURCE_DIR "' describe --always --dirty 2>/dev/null", "r");
  if (!pipe) return "unknown";
  char buf[128] = {};
  const bool got = fgets(buf, sizeof buf, pipe) != nullptr;
  pclose(pipe);
  std::string commit = got ? std::string(buf) : "unknown";
  while (!commit.empty() && (commit.back() == '\n' || commit.back() == '\r')) commit.pop_back();
  return commit.empty() ? "unknown" : commit;
}

}  // namespace dytanvo::bench
