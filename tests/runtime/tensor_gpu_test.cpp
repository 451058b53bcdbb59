// Tensors of rank 1 to 6: extents and strides, slices along any axis, host transfers of strided
// views (one copy per dense run), and the refusals an op meets when it is given the wrong rank.
#include <gtest/gtest.h>

#include <numeric>
#include <string>
#include <vector>

#include "runtime/error.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

// Row-major index of (b, c, u, v, h, w) in extents `d`.
int64_t flat(const rt::Dims& d, std::initializer_list<int64_t> index) {
  int64_t at = 0, i = 0;
  for (int64_t x : index) at = at * d[int(i++)] + x;
  return at;
}

TEST(Dims, RefusesRanksOutsideOneToSixAndNegativeExtents) {
  EXPECT_THROW(rt::Dims({1, 2, 3, 4, 5, 6, 7}), rt::RuntimeError);
  EXPECT_THROW(rt::Dims(std::vector<int64_t>{}), rt::RuntimeError);
  EXPECT_THROW(rt::Dims({2, -1}), rt::RuntimeError);
  const rt::Dims d{2, 3, 9, 9, 4, 5};
  EXPECT_EQ(d.rank(), 6);
  EXPECT_EQ(d.numel(), 2 * 3 * 9 * 9 * 4 * 5);
  EXPECT_EQ(d.str(), "[2,3,9,9,4,5]");
}

// A cost volume (B, C, U, V, H, W): a slice of the displacement axis U and one of the rows H
// read back as the host computes them, and written into without touching the rest.
TEST_F(GpuTest, RankSixSlicesTransferAndLeaveTheRestAlone) {
  rt::Program program(context(), "tensor_rank6");
  const rt::Dims d{2, 3, 5, 4, 3, 6};
  rt::Tensor volume = program.persistent_nd(d, "volume");
  EXPECT_EQ(volume.rank(), 6);
  EXPECT_TRUE(volume.contiguous());
  EXPECT_FALSE(volume.is_nchw());
  const rt::Tensor u = volume.slice(2, 1, 3).slice(4, 1, 2);
  EXPECT_FALSE(u.contiguous());
  EXPECT_EQ(u.dims(), rt::Dims({2, 3, 3, 4, 2, 6}));
  program.finalize();

  std::vector<float> all(size_t(d.numel()));
  std::iota(all.begin(), all.end(), 0.0f);
  program.write(volume, all);
  std::vector<float> want;
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t c = 0; c < 3; ++c)
      for (int64_t i = 1; i < 4; ++i)
        for (int64_t v = 0; v < 4; ++v)
          for (int64_t h = 1; h < 3; ++h)
            for (int64_t w = 0; w < 6; ++w) want.push_back(all[size_t(flat(d, {b, c, i, v, h, w}))]);
  EXPECT_EQ(program.read(u), want);

  program.write(u, std::vector<float>(want.size(), -1.0f));
  const std::vector<float> after = program.read(volume);
  size_t changed = 0;
  for (size_t i = 0; i < after.size(); ++i) changed += after[i] != all[i] ? 1 : 0;
  EXPECT_EQ(changed, want.size());
  EXPECT_EQ(after[size_t(flat(d, {1, 2, 3, 3, 2, 5}))], -1.0f);
  EXPECT_EQ(after[size_t(flat(d, {1, 2, 4, 3, 2, 5}))], all[size_t(flat(d, {1, 2, 4, 3, 2, 5}))]);
}

// 3-D convolution weights (Co, Ci, 1, 3, 3) as a constant, viewed flat and back.
TEST_F(GpuTest, RankFiveConstantReshapes) {
  rt::Program program(context(), "tensor_rank5");
  std::vector<float> w(4 * 2 * 9);
  std::iota(w.begin(), w.end(), 1.0f);
  const rt::Tensor weights = program.constant_nd(rt::Dims{4, 2, 1, 3, 3}, "w", w);
  EXPECT_EQ(weights.rank(), 5);
  EXPECT_EQ(weights.stride(0), 18u);
  EXPECT_EQ(weights.extent(), 72u);
  const rt::Tensor as_nchw = weights.reshaped_nd(rt::Dims{4, 2, 3, 3});
  EXPECT_TRUE(as_nchw.is_nchw());
  EXPECT_EQ(as_nchw.shape(), (rt::Shape{4, 2, 3, 3}));
  program.finalize();
  EXPECT_EQ(program.read(weights), w);
}

TEST_F(GpuTest, NchwAccessorsAndRankChecksNameTheTensor) {
  rt::Program program(context(), "tensor_rank_checks");
  const rt::Tensor v = program.intermediate_nd(rt::Dims{1, 2, 3, 3, 4, 4}, "corr_volume");
  try {
    (void)v.shape();
    FAIL() << "shape() of a rank-6 tensor must throw";
  } catch (const rt::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("corr_volume"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rank 6"), std::string::npos) << e.what();
  }
  try {
    rt::expect_rank("sep_conv4d", "input", v, 5);
    FAIL() << "expect_rank must throw";
  } catch (const rt::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("sep_conv4d: input 'corr_volume' is rank 6 [1,2,3,3,4,4], expected rank 5"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(rt::expect_shape("conv2d", "input", v, {1, 2, 3, 3}), rt::RuntimeError);
  EXPECT_THROW((void)v.slice(6, 0, 1), rt::RuntimeError);
  EXPECT_THROW((void)v.slice(3, 2, 2), rt::RuntimeError);
  // A channel slice of an NCHW tensor keeps its layout and stays NCHW.
  const rt::Tensor x = program.intermediate(rt::Shape{2, 8, 3, 5}, "x").with_layout(rt::ChannelLayout::ChannelQuads);
  const rt::Tensor s = x.channels(4, 4);
  EXPECT_TRUE(s.is_nchw());
  EXPECT_EQ(s.layout(), rt::ChannelLayout::ChannelQuads);
  EXPECT_EQ(s.batch_stride(), 8u * 15u);
  EXPECT_EQ(s.extent(), 8u * 15u + 4u * 15u);
}

}  // namespace
}  // namespace dytanvo::test
