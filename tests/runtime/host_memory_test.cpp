// HugePageMapping: whole aligned huge pages, usable memory, and advised for transparent huge
// pages where the kernel has them (the THPeligible flag of its mapping in /proc/self/smaps).
#include "runtime/host_memory.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

namespace dytanvo::rt {
namespace {

// The kernel's THP mode ("always", "madvise" or "never"), empty when it has no THP.
std::string thp_mode() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(in, line);
  const auto open = line.find('['), close = line.find(']');
  return open == std::string::npos || close == std::string::npos ? "" : line.substr(open + 1, close - open - 1);
}

// The THPeligible value of the mapping that starts at `address`, or -1 when none is listed.
int thp_eligible(const void* address) {
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool in_mapping = false;
  char start[32];
  std::snprintf(start, sizeof start, "%lx-", static_cast<unsigned long>(reinterpret_cast<uintptr_t>(address)));
  while (std::getline(smaps, line)) {
    if (line.find('-') != std::string::npos && std::isxdigit(static_cast<unsigned char>(line[0])) &&
        line.find(' ') > line.find('-'))
      in_mapping = line.rfind(start, 0) == 0;
    else if (in_mapping && line.rfind("THPeligible:", 0) == 0)
      return std::stoi(line.substr(12));
  }
  return -1;
}

TEST(HugePageMapping, RoundsUpToWholeAlignedHugePages) {
  HugePageMapping m(3 * (1u << 20) + 5);
  EXPECT_EQ(m.bytes(), 2 * HugePageMapping::kHugePage);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(m.data()) % HugePageMapping::kHugePage, 0u);
  // All of it is usable memory, zeroed.
  auto* bytes = static_cast<unsigned char*>(m.data());
  EXPECT_EQ(bytes[0], 0);
  EXPECT_EQ(bytes[m.bytes() - 1], 0);
  std::memset(bytes, 0xab, m.bytes());
  EXPECT_EQ(bytes[m.bytes() / 2], 0xab);
}

// Whether this process may have transparent huge pages at all ("THP_enabled" in
// /proc/self/status; 0 after prctl(PR_SET_THP_DISABLE), as some container runtimes set).
bool thp_enabled_for_process() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("THP_enabled:", 0) == 0) return std::stoi(line.substr(12)) != 0;
  return true;  // kernels before 5.0 do not say
}

TEST(HugePageMapping, IsAdvisedForTransparentHugePages) {
  const std::string mode = thp_mode();
  if (mode.empty() || mode == "never") GTEST_SKIP() << "the kernel's transparent huge pages are off (" << mode << ")";
  if (!thp_enabled_for_process()) GTEST_SKIP() << "transparent huge pages are disabled for this process";
  HugePageMapping m(HugePageMapping::kHugePage);
  EXPECT_TRUE(m.advised());
  const int eligible = thp_eligible(m.data());
  if (eligible < 0) GTEST_SKIP() << "this kernel's /proc/self/smaps has no THPeligible field";
  EXPECT_EQ(eligible, 1) << "THP mode " << mode;
}

}  // namespace
}  // namespace dytanvo::rt
