// Program behaviour on the device: segments, hazard-tracked barriers, arena reuse, transfers of
// strided views. Uses 1x1 conv2d with known weights as the work.
#include <gtest/gtest.h>

#include "runtime/error.h"
#include "runtime/ops/conv2d.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

// A 1x1 convolution that multiplies every channel by `factor`.
rt::ops::Conv2dWeights scaling(rt::Program& p, const std::string& name, int channels, float factor) {
  std::vector<float> w(size_t(channels) * channels, 0.0f);
  for (int c = 0; c < channels; ++c) w[size_t(c) * channels + c] = factor;
  return rt::ops::conv2d_weights(p, name, w, {}, channels, channels, rt::ops::Conv2dGeometry::square(1));
}

std::vector<float> iota(size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = float(i % 97) - 40.0f;
  return v;
}

TEST_F(GpuTest, ProgramChainsReuseArenaAndPlaceBarriers) {
  rt::Program p(context(), "chain");
  const rt::Shape s{1, 3, 17, 19};
  rt::Tensor x = p.persistent(s, "x"), y = p.persistent(s, "y");
  auto w2 = scaling(p, "x2", 3, 2.0f);
  rt::Tensor a = p.intermediate(s, "a"), b = p.intermediate(s, "b"), c = p.intermediate(s, "c");
  rt::ops::conv2d(p, "a", x, w2, a);
  rt::ops::conv2d(p, "b", a, w2, b);
  rt::ops::conv2d(p, "c", b, w2, c);
  rt::ops::conv2d(p, "y", c, w2, y);
  p.finalize();
  // a and c never live together, so the arena holds x, y and two intermediates, not three.
  const uint64_t bytes = ((s.numel() * 4 + 63) / 64) * 64;
  EXPECT_EQ(p.arena_bytes(), 4 * bytes);
  EXPECT_EQ(p.barrier_count(), 3u);
  const auto in = iota(s.numel());
  p.write(x, in);
  p.run();
  const auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], in[i] * 16.0f) << i;
}

TEST_F(GpuTest, IndependentDispatchesShareNoBarrier) {
  rt::Program p(context(), "fanout");
  const rt::Shape s{1, 4, 8, 8};
  rt::Tensor x = p.persistent(s, "x"), cat = p.persistent({1, 8, 8, 8}, "cat");
  auto w2 = scaling(p, "x2", 4, 2.0f), w3 = scaling(p, "x3", 4, 3.0f);
  // Two producers write disjoint channel slices of one tensor: a concatenation without a copy.
  rt::ops::conv2d(p, "twice", x, w2, cat.channels(0, 4));
  rt::ops::conv2d(p, "thrice", x, w3, cat.channels(4, 4));
  p.finalize();
  EXPECT_EQ(p.barrier_count(), 0u);
  const auto in = iota(s.numel());
  p.write(x, in);
  p.run();
  const auto out = p.read(cat);
  for (size_t i = 0; i < in.size(); ++i) {
    ASSERT_EQ(out[i], 2 * in[i]);
    ASSERT_EQ(out[in.size() + i], 3 * in[i]);
  }
}

TEST_F(GpuTest, SegmentsRunSeparately) {
  rt::Program p(context(), "segments");
  const rt::Shape s{1, 2, 5, 6};
  rt::Tensor x = p.persistent(s, "x"), mid = p.persistent(s, "mid"), y = p.persistent(s, "y");
  auto w2 = scaling(p, "x2", 2, 2.0f);
  const int first = p.begin_segment("first");
  rt::ops::conv2d(p, "first", x, w2, mid);
  const int second = p.begin_segment("second");
  rt::ops::conv2d(p, "second", mid, w2, y);
  p.finalize(/*timestamps=*/true);
  EXPECT_EQ(p.segment_count(), 2);
  EXPECT_EQ(p.segment_index("second"), second);
  const auto in = iota(s.numel());
  p.write(x, in);
  p.run(first);
  p.run(second);
  p.run(second);  // a segment can be replayed on its own
  auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], 4 * in[i]);
  if (context().info().timestamps) {
    EXPECT_EQ(p.timings(first).size(), 1u);
    EXPECT_GE(p.segment_ms(second), 0.0);
  }
}

TEST_F(GpuTest, IntermediateCrossingSegmentsIsRejected) {
  rt::Program p(context(), "crossing");
  const rt::Shape s{1, 2, 4, 4};
  rt::Tensor x = p.persistent(s, "x"), y = p.persistent(s, "y"), mid = p.intermediate(s, "mid");
  auto w = scaling(p, "w", 2, 1.0f);
  rt::ops::conv2d(p, "a", x, w, mid);
  p.begin_segment("later");
  rt::ops::conv2d(p, "b", mid, w, y);
  EXPECT_THROW(p.finalize(), rt::RuntimeError);
}

TEST_F(GpuTest, StridedViewTransfers) {
  rt::Program p(context(), "views");
  rt::Tensor t = p.persistent({2, 5, 3, 3}, "t");
  p.finalize();
  p.fill_slot(t, 0.0f);
  const rt::Tensor slice = t.channels(1, 2);
  const auto in = iota(slice.shape().numel());
  p.write(slice, in);
  EXPECT_EQ(p.read(slice), in);
  const auto all = p.read(t);
  EXPECT_EQ(all[0], 0.0f);                   // channel 0 untouched
  EXPECT_EQ(all[9], in[0]);                  // batch 0, channel 1
  EXPECT_EQ(all[45 + 9], in[18]);            // batch 1, channel 1
  EXPECT_THROW(p.write(slice, std::vector<float>(3)), rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
