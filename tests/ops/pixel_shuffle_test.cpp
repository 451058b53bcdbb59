// pixel_shuffle against PixelShuffle's definition (a pure permutation, so exact), on channel
// views in and out and a batch of 2, and its argument checks.
#include "runtime/ops/pixel_shuffle.h"

#include <random>

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

// out[n][c][y][x] = in[n][c r² + (y % r) r + x % r][y / r][x / r]
std::vector<float> shuffled(const std::vector<float>& in, const rt::Shape& s, int r) {
  const int c_out = s.c / (r * r), oh = s.h * r, ow = s.w * r;
  std::vector<float> out(in.size());
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < c_out; ++c)
      for (int y = 0; y < oh; ++y)
        for (int x = 0; x < ow; ++x) {
          const int ci = (c * r + y % r) * r + x % r;
          out[((size_t(n) * c_out + c) * oh + y) * ow + x] = in[((size_t(n) * s.c + ci) * s.h + y / r) * s.w + x / r];
        }
  return out;
}

void check_shuffle(const rt::Shape& s, int r) {
  rt::Program program(context(), "pixel_shuffle_test");
  rt::Tensor parent = program.persistent({s.n, s.c + 3, s.h, s.w}, "x.parent");
  rt::Tensor x = parent.channels(2, s.c);
  GuardedOutput out = guarded_output(program, rt::ops::pixel_shuffle_output_shape(s, r), "y", 1, 2);
  rt::ops::pixel_shuffle(program, "shuffle", x, r, out.view);
  program.finalize();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  std::vector<float> v(size_t(s.numel()));
  for (auto& e : v) e = u(rng);
  program.write(parent, std::vector<float>(size_t(parent.shape().numel()), 1e30f));
  program.write(x, v);
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), shuffled(v, s, r), 0.0, "pixel_shuffle " + s.str());
}

TEST_F(GpuTest, PixelShuffleMatchesTheDefinition) {
  check_shuffle({2, 8, 7, 10}, 2);  // PWC-Net's upsampler shape: 2 channels x 4 phases
  check_shuffle({1, 18, 5, 3}, 3);
}

TEST_F(GpuTest, PixelShuffleRejectsBadShapes) {
  rt::Program program(context(), "pixel_shuffle_bad");
  rt::Tensor x = program.persistent({1, 6, 4, 4}, "x");
  rt::Tensor y = program.persistent({1, 1, 8, 8}, "y");
  EXPECT_THROW(rt::ops::pixel_shuffle(program, "bad_channels", x, 2, y), rt::RuntimeError);
  rt::Tensor x8 = program.persistent({1, 8, 4, 4}, "x8");
  EXPECT_THROW(rt::ops::pixel_shuffle(program, "bad_output", x8, 2, y), rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
