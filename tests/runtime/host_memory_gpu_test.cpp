// Device buffers in imported huge-page host memory (CPU drivers with VK_EXT_external_memory_host,
// see runtime/host_memory.h): which buffers are imported, and that programs on them compute and
// transfer as on driver-allocated memory, with the validation layer watching.
#include <gtest/gtest.h>

#include <cstdlib>

#include "runtime/buffer.h"
#include "runtime/host_memory.h"
#include "runtime/ops/conv2d.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

TEST_F(GpuTest, LargeDeviceBuffersAreImportedOnCpuDrivers) {
  const auto& info = context().info();
  if (!info.is_cpu()) {
    EXPECT_FALSE(info.host_pointer_import) << "GPUs keep their own device memory";
    return;
  }
  if (!info.host_pointer_import) GTEST_SKIP() << info.name << " does not import host memory for device buffers";
  rt::Buffer large(context(), rt::kHostImportMinBytes + 12, rt::Buffer::Kind::Device, "large");
  ASSERT_NE(large.host_memory(), nullptr);
  EXPECT_GE(large.host_memory()->bytes(), large.bytes());
  EXPECT_EQ(large.host_memory()->bytes() % rt::HugePageMapping::kHugePage, 0u);
  rt::Buffer small(context(), rt::kHostImportMinBytes - 4, rt::Buffer::Kind::Device, "small");
  EXPECT_EQ(small.host_memory(), nullptr);
  rt::Buffer staging(context(), rt::kHostImportMinBytes * 2, rt::Buffer::Kind::Staging, "staging");
  EXPECT_EQ(staging.host_memory(), nullptr);
}

// DYTANVO_HUGE_PAGES=0 keeps every buffer in the driver's own memory (for comparing the two).
TEST_F(GpuTest, HugePagesCanBeTurnedOff) {
  if (!context().info().host_pointer_import) GTEST_SKIP() << "the device imports no host memory anyway";
  setenv("DYTANVO_HUGE_PAGES", "0", 1);
  rt::ContextOptions options;
  options.validation = true;
  options.cache_dir = "none";
  rt::Context plain(options);
  unsetenv("DYTANVO_HUGE_PAGES");
  EXPECT_FALSE(plain.info().host_pointer_import);
  rt::Buffer large(plain, rt::kHostImportMinBytes * 2, rt::Buffer::Kind::Device, "large");
  EXPECT_EQ(large.host_memory(), nullptr);
  EXPECT_EQ(plain.validation_messages(), 0u);
}

// A 1x1 convolution (x3) between tensors of 4 MiB each, so the arena holding them is imported
// where the device allows it; the persistent output is read back through a staging copy.
TEST_F(GpuTest, ProgramsComputeOnImportedMemory) {
  rt::Program p(context(), "imported");
  const rt::Shape s{1, 4, 512, 512};
  rt::Tensor x = p.persistent(s, "x"), y = p.persistent(s, "y");
  std::vector<float> w(16, 0.0f);
  for (int c = 0; c < 4; ++c) w[size_t(c) * 4 + c] = 3.0f;
  auto weights = rt::ops::conv2d_weights(p, "x3", w, {}, 4, 4, rt::ops::Conv2dGeometry::square(1));
  rt::ops::conv2d(p, "x3", x, weights, y);
  p.finalize();
  std::vector<float> in(s.numel());
  for (size_t i = 0; i < in.size(); ++i) in[i] = float(int(i % 1013) - 500) * 0.25f;
  p.write(x, in);
  p.run();
  const auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], 3.0f * in[i]) << i;
}

}  // namespace
}  // namespace dytanvo::test
