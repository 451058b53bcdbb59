// Program behaviour on the device: segments, hazard-tracked barriers, arena reuse, transfers of
// strided views. Uses 1x1 conv2d with known weights as the work.
#include <gtest/gtest.h>

#include <cmath>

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

// Shared scratch: one buffer per name, as large as the largest request; the uses are ordered by
// barriers like any other tensor's (here: a write through the small view, then a read through the
// large one that covers it).
TEST_F(GpuTest, SharedScratchIsOneBufferPerNameSizedForTheLargest) {
  rt::Program p(context(), "shared");
  const rt::Shape small{1, 2, 8, 8}, large{1, 4, 8, 8};
  rt::Tensor x = p.persistent(small, "x"), y = p.persistent(large, "y");
  rt::Tensor a = p.shared_scratch(small, "scratch"), b = p.shared_scratch(large, "scratch");
  rt::Tensor other = p.shared_scratch(small, "other");
  EXPECT_EQ(a.slot(), b.slot());
  EXPECT_NE(a.slot(), other.slot());
  auto w2 = scaling(p, "x2", 2, 2.0f), w1 = scaling(p, "x1", 4, 1.0f);
  rt::ops::conv2d(p, "to_scratch", x, w2, a);
  rt::ops::conv2d(p, "from_scratch", b, w1, y);
  p.finalize();
  const uint64_t slot_bytes = ((small.numel() * 4 + 63) / 64) * 64, large_bytes = ((large.numel() * 4 + 63) / 64) * 64;
  EXPECT_EQ(p.dedicated_bytes(), large_bytes + slot_bytes);
  EXPECT_EQ(p.barrier_count(), 1u);
  // b's last two channels are never written; from_scratch reads them through zero weights, and
  // 0 x NaN would be NaN, so they must not hold whatever the memory had before.
  p.fill_slot(b, 0.0f);
  const auto in = iota(small.numel());
  p.write(x, in);
  p.run();
  const auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], in[i] * 2.0f) << i;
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

// write() submits nothing: its copy goes in front of the next run, in the same submission. A
// read, a second write of the same tensor or a fill in between submits the pending copies first,
// so every call still sees the writes made before it.
TEST_F(GpuTest, WritesGoWithTheNextRunAndStayOrdered) {
  rt::Program p(context(), "deferred_writes");
  const rt::Shape s{1, 2, 5, 6};
  rt::Tensor x = p.persistent(s, "x"), y = p.persistent(s, "y"), z = p.persistent(s, "z");
  auto w2 = scaling(p, "x2", 2, 2.0f);
  rt::ops::conv2d(p, "y", x, w2, y);
  p.finalize();
  const auto in = iota(s.numel());
  std::vector<float> other(in.size());
  for (size_t i = 0; i < in.size(); ++i) other[i] = 3.0f * in[i] + 1.0f;
  const uint64_t before = context().submissions();
  p.write(x, in);
  p.write(z, other);
  EXPECT_EQ(context().submissions(), before) << "write() submitted on its own";
  p.run();
  EXPECT_EQ(context().submissions(), before + 1) << "the writes and the run in one submission";
  auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], 2 * in[i]) << i;
  EXPECT_EQ(p.read(z), other);

  p.write(x, other);  // read before any run: the copy is submitted first
  EXPECT_EQ(p.read(x), other);
  p.write(x, in);     // written twice before a run: the run sees the last
  p.write(x, other);
  p.run();
  out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], 2 * other[i]) << i;
  p.write(z, in);     // a fill after a write overwrites it
  p.fill_slot(z, 5.0f);
  for (float v : p.read(z)) ASSERT_EQ(v, 5.0f);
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

// A segment's timings need only that segment to have run (Odometry records one matching
// segment per pyramid turn and runs one of them per pair).
TEST_F(GpuTest, TimingsOfASegmentNeedOnlyThatSegmentRun) {
  if (!context().info().timestamps) GTEST_SKIP() << "device has no timestamps";
  rt::Program p(context(), "segment_timings");
  const rt::Shape s{1, 2, 5, 6};
  rt::Tensor x = p.persistent(s, "x"), y = p.persistent(s, "y"), z = p.persistent(s, "z"), u = p.persistent(s, "u");
  auto w2 = scaling(p, "x2", 2, 2.0f);
  p.begin_segment("never run");
  rt::ops::conv2d(p, "unused", x, w2, y);
  const int ran = p.begin_segment("run");
  rt::ops::conv2d(p, "used", x, w2, z);
  rt::ops::conv2d(p, "used_again", z, w2, u);
  p.finalize(/*timestamps=*/true);
  p.write(x, iota(s.numel()));
  p.run(ran);
  const auto t = p.timings(ran);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].name, "used");
  EXPECT_GE(t[1].ms, 0.0);
  EXPECT_THROW(p.timings(2), rt::RuntimeError);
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

namespace dytanvo::test {
namespace {

// With one buffer capped at 6 KiB, the two layers' packed weights (2.3 KiB and 4.6 KiB) land in
// separate constant buffers and the results are unchanged; a constant larger than the cap is
// refused with its name.
TEST_F(GpuTest, ConstantsSplitAcrossBuffersWhenTheyExceedOneBuffer) {
  rt::ContextOptions options;
  options.validation = true;
  options.cache_dir = "none";
  options.max_buffer_bytes = 6144;
  rt::Context small(options);
  rt::Program p(small, "split_constants");
  const rt::Shape s{1, 24, 3, 3};
  std::vector<float> w1(24 * 24, 0.0f);
  for (int c = 0; c < 24; ++c) w1[size_t(c) * 24 + c] = 2.0f;
  auto a = rt::ops::conv2d_weights(p, "a", w1, {}, 24, 24, rt::ops::Conv2dGeometry::square(1));
  std::vector<float> big(48 * 24, 0.0f);
  for (int c = 0; c < 24; ++c) big[size_t(c) * 24 + c] = 3.0f;
  auto b = rt::ops::conv2d_weights(p, "b", big, {}, 48, 24, rt::ops::Conv2dGeometry::square(1));
  rt::Tensor x = p.persistent(s, "x"), mid = p.persistent(s, "mid"), y = p.persistent({1, 48, 3, 3}, "y");
  rt::ops::conv2d(p, "a", x, a, mid);
  rt::ops::conv2d(p, "b", mid, b, y);
  p.finalize();
  EXPECT_NE(a.packed.slot()->buffer, b.packed.slot()->buffer);
  const auto in = iota(s.numel());
  p.write(x, in);
  p.run();
  const auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], 6 * in[i]);
  for (size_t i = in.size(); i < out.size(); ++i) ASSERT_EQ(out[i], 0.0f);

  rt::Program too_big(small, "too_big");
  too_big.constant({1, 1, 1, 2048}, "huge", std::vector<float>(2048, 1.0f));
  try {
    too_big.finalize();
    ADD_FAILURE() << "a constant larger than one buffer was accepted";
  } catch (const rt::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("huge"), std::string::npos) << e.what();
  }
  EXPECT_EQ(small.validation_messages(), 0u);
}

TEST_F(GpuTest, FourComponentTexelBindingMustStartOnAWholeTexel) {
  rt::Program p(context(), "texel4");
  auto w = scaling(p, "w", 2, 1.0f);
  // The same weights seen one float later (one float shorter, so the view stays inside its
  // storage): the kernel reads them as RGBA32F texels.
  rt::Shape shorter = w.packed.shape();
  shorter.w -= 1;
  w.packed = rt::Tensor(w.packed.slot(), 1, shorter, w.packed.batch_stride());
  rt::Tensor x = p.persistent({1, 2, 4, 4}, "x"), y = p.persistent({1, 2, 4, 4}, "y");
  rt::ops::conv2d(p, "misaligned", x, w, y);
  try {
    p.finalize();
    ADD_FAILURE() << "a misaligned RGBA texel binding was accepted";
  } catch (const rt::RuntimeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("misaligned"), std::string::npos) << what;
    EXPECT_NE(what.find("4-component texel"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace dytanvo::test

namespace dytanvo::test {
namespace {

// fp16 storage: the arena holds halves, transfers round to nearest even and convert back, the
// chain of scalings is exact (small integers times powers of two), fill_slot plants halves.
TEST_F(GpuTest, Fp16ProgramStoresHalvesAndConvertsOnTransfer) {
  rt::Program p(context(), "fp16_chain", rt::Element::F16);
  const rt::Shape s{1, 3, 17, 19};
  rt::Tensor x = p.persistent(s, "x"), y = p.persistent(s, "y");
  auto w2 = scaling(p, "x2", 3, 2.0f);
  rt::Tensor a = p.intermediate(s, "a");
  rt::ops::conv2d(p, "a", x, w2, a);
  rt::ops::conv2d(p, "y", a, w2, y);
  p.finalize();
  EXPECT_EQ(p.storage(), rt::Element::F16);
  EXPECT_EQ(x.element(), rt::Element::F16);
  EXPECT_EQ(p.arena_bytes(), 3 * ((s.numel() * 2 + 63) / 64) * 64);  // x, y, a at 2 bytes each
  const auto in = iota(s.numel());
  p.write(x, in);
  p.run();
  const auto out = p.read(y);
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], in[i] * 4.0f) << i;

  // 1 + 2^-11 lies halfway between the halves 1 and 1 + 2^-10 and rounds to the even one, 1;
  // 1 + 3 * 2^-11 lies halfway between 1 + 2^-10 and 1 + 2^-9 and rounds to 1 + 2^-9; 70000 is
  // past the largest half (65504) and becomes +Inf.
  std::vector<float> probe(s.numel(), 0.0f);
  probe[0] = 1.0f + 1.0f / 2048, probe[1] = 1.0f + 3.0f / 2048, probe[2] = 70000.0f, probe[3] = -0.1f;
  p.write(x, probe);
  const auto back = p.read(x);
  EXPECT_EQ(back[0], 1.0f);
  EXPECT_EQ(back[1], 1.0f + 4.0f / 2048);
  EXPECT_TRUE(std::isinf(back[2]) && back[2] > 0);
  EXPECT_NEAR(back[3], -0.1f, 0.1f / 2048);
  p.fill_slot(y, -3.5f);
  for (float v : p.read(y)) ASSERT_EQ(v, -3.5f);
}

// A constant made with Element::F32 stays exact in an fp16 program (resize's index table); a
// storage binding whose tensor has the other element type is refused with both names.
TEST_F(GpuTest, Fp16ProgramKeepsFp32ConstantsAndChecksBindingTypes) {
  rt::Program p(context(), "fp16_types", rt::Element::F16);
  const rt::Tensor exact = p.constant({1, 1, 1, 4}, "table", {1.0f + 1.0f / 4096, 2.0f, 3.0f, 4.0f}, rt::Element::F32);
  const rt::Tensor rounded = p.constant({1, 1, 1, 4}, "weights", {1.0f + 1.0f / 4096, 2.0f, 3.0f, 4.0f});
  EXPECT_EQ(exact.element(), rt::Element::F32);
  EXPECT_EQ(rounded.element(), rt::Element::F16);
  rt::Tensor x = p.persistent({1, 1, 2, 2}, "x"), y = p.persistent({1, 1, 2, 2}, "y");
  rt::Dispatch d;
  d.name = "mixed";
  d.shader = "eltwise";
  d.bindings = {{y, true}, {x, false}, {exact.reshaped({1, 1, 2, 2}), false}};
  try {
    p.add(d);
    ADD_FAILURE() << "an fp32 tensor bound to an fp16 storage binding was accepted";
  } catch (const rt::RuntimeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("table"), std::string::npos) << what;
    EXPECT_NE(what.find("fp32"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace dytanvo::test
