// NumPy legacy RandomState parity and the seeded cow mask against the reference model.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "dytanvo/input/cow_mask.h"
#include "input_fixtures.h"

namespace dytanvo {
namespace {

const std::vector<uint32_t> kSeeds = {0, 1, 7, 42, 2024, 123456789, 4294967295u};

weights::SafetensorsFile fixtures() { return weights::SafetensorsFile::open(test::fixture_path("cow_mask.safetensors")); }

TEST(LegacyRandomState, MatchesNumpyBitExactly) {
  const auto file = fixtures();
  for (uint32_t seed : kSeeds) {
    const std::string s = "s" + std::to_string(seed);
    LegacyRandomState raw(seed);
    for (int64_t v : test::tensor_int64(file, s + ".uint32")) EXPECT_EQ(raw.next_uint32(), uint64_t(v)) << s;
    LegacyRandomState rng(seed);
    for (double v : test::tensor_doubles(file, s + ".samples")) EXPECT_EQ(rng.random_double(), v) << s;
    for (double v : test::tensor_doubles(file, s + ".uniforms")) EXPECT_EQ(rng.uniform(-3.0, 5.0), v) << s;
    for (double v : test::tensor_doubles(file, s + ".normals")) EXPECT_EQ(rng.standard_normal(), v) << s;
  }
}

TEST(CowMask, ErfinvMatchesTorch) {
  const auto file = fixtures();
  const auto y = test::tensor_doubles(file, "erfinv.y"), x = test::tensor_doubles(file, "erfinv.x");
  for (size_t i = 0; i < y.size(); ++i) {
    // erf is flat near |y| = 1: the answer is only defined to ~1e-16 / erf'(x).
    const double conditioning = 1.0 / (2.0 / std::sqrt(M_PI) * std::exp(-x[i] * x[i]));
    EXPECT_NEAR(erfinv(y[i]), x[i], 4e-16 * std::max(1.0, std::fabs(x[i])) * conditioning) << y[i];
  }
  EXPECT_EQ(erfinv(0.0), 0.0);
  EXPECT_TRUE(std::isinf(erfinv(1.0)));
  EXPECT_TRUE(std::isnan(erfinv(1.5)));
}

TEST(CowMask, KernelTapsMatchTheReferenceFloat32Arithmetic) {
  const auto file = fixtures();
  for (uint32_t seed : kSeeds) {
    const std::string key = "s" + std::to_string(seed) + "_112x160";
    const double sigma = test::tensor_doubles(file, key + ".scalars")[2];
    const auto taps = cow_gaussian_taps(sigma, 60.0);
    const cv::Mat expected = test::tensor_mat(file, key + ".taps");
    ASSERT_EQ(taps.size(), 723u);
    ASSERT_EQ(expected.total(), 723u);
    for (size_t i = 0; i < taps.size(); ++i) {
      // NumPy's float32 exp is its own SIMD code (up to ~2.5 ulp from the correctly rounded
      // value) where std::exp is glibc's expf: allow 3 float32 ulps.
      const float e = expected.at<float>(int(i));
      EXPECT_LE(std::fabs(taps[i] - e), 3 * (std::nextafter(e, 1.0f) - e)) << key << " tap " << i;
    }
  }
}

// Bit-exact draws (p, sigma, normals); the blur and the statistics agree to rounding
// (the reference's SciPy picks an FFT convolution whose rounding cannot be reproduced), and
// the mask agrees except where a pixel lies within rounding distance of the threshold.
TEST(CowMask, SeededMasksMatchTheReference) {
  const auto file = fixtures();
  for (uint32_t seed : kSeeds) {
    for (auto [h, w] : {std::pair{112, 160}, {80, 144}, {128, 192}}) {
      const std::string key = "s" + std::to_string(seed) + "_" + std::to_string(h) + "x" + std::to_string(w);
      LegacyRandomState rng(seed);
      const CowMaskDraw d = draw_cow_mask(h, w, rng);
      const auto scalars = test::tensor_doubles(file, key + ".scalars");  // p, tau, sigma, threshold
      EXPECT_EQ(d.proportion, scalars[0]) << key;
      EXPECT_NEAR(d.tau, scalars[1], 1e-15) << key;
      // exp/log of NumPy (possibly SIMD) and glibc may differ in the last bit.
      EXPECT_NEAR(d.sigma, scalars[2], 4 * std::numeric_limits<double>::epsilon() * scalars[2]) << key;
      EXPECT_EQ(test::compare(d.noise, test::tensor_mat(file, key + ".noise")).count, 0u) << key;
      const cv::Mat smooth = test::tensor_mat(file, key + ".smooth");
      double scale = 0;
      for (int i = 0; i < int(smooth.total()); ++i) scale = std::max(scale, std::fabs(smooth.ptr<double>()[i]));
      const auto ds = test::compare(d.smooth, smooth, 1e-6 * scale);  // tap ulps dominate
      EXPECT_EQ(ds.count, 0u) << key << " max " << ds.max << " of " << scale;
      EXPECT_NEAR(d.threshold, scalars[3], 1e-6 * scale) << key;

      const cv::Mat expected = test::tensor_mat(file, key + ".mask");
      int unexplained = 0, near_threshold = 0;
      for (int i = 0; i < h * w; ++i) {
        if (d.mask.ptr<float>()[i] == expected.ptr<float>()[i]) continue;
        if (std::fabs(smooth.ptr<double>()[i] - scalars[3]) < 1e-5 * scale) ++near_threshold;
        else ++unexplained;
      }
      EXPECT_EQ(unexplained, 0) << key;
      EXPECT_EQ(near_threshold, 0) << key << " (tolerated in principle: pixels at the threshold)";
      const double fraction = cv::mean(d.mask)[0];
      EXPECT_GT(fraction, 0.1) << key;
      EXPECT_LT(fraction, 0.9) << key;
    }
  }
}

TEST(CowMask, SameSeedSameMaskDifferentSeedDifferentMask) {
  LegacyRandomState a(5), b(5), c(6);
  const cv::Mat ma = cow_mask(112, 160, a), mb = cow_mask(112, 160, b), mc = cow_mask(112, 160, c);
  EXPECT_EQ(cv::countNonZero(ma != mb), 0);
  EXPECT_GT(cv::countNonZero(ma != mc), 0);
  EXPECT_EQ(ma.type(), CV_32F);
  // A second mask from the same generator continues its stream (the reference draws one
  // mask per pair from the global RandomState).
  EXPECT_GT(cv::countNonZero(cow_mask(112, 160, a) != ma), 0);
}

TEST(CowMask, PairwiseSumIsNumpys) {
  std::vector<double> v(1000);
  for (size_t i = 0; i < v.size(); ++i) v[i] = 1.0 / double(i + 1);
  double naive = 0;
  for (double x : v) naive += x;
  EXPECT_NEAR(numpy_pairwise_sum(v.data(), v.size()), naive, 1e-12);
  EXPECT_EQ(numpy_pairwise_sum(v.data(), 3), 1.0 + 0.5 + 1.0 / 3);
}

}  // namespace
}  // namespace dytanvo
