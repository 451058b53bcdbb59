#include "dytanvo/input/cow_mask.h"

#include <cmath>
#include <limits>

namespace dytanvo {

// ---------------------------------------------------------------- NumPy legacy RandomState

double LegacyRandomState::random_double() {
  const uint32_t a = next_uint32() >> 5, b = next_uint32() >> 6;
  return (a * 67108864.0 + b) / 9007199254740992.0;
}

double LegacyRandomState::uniform(double low, double high) { return low + (high - low) * random_double(); }

double LegacyRandomState::standard_normal() {
  if (has_gauss_) {
    has_gauss_ = false;
    return gauss_;
  }
  double x1, x2, r2;
  do {  // Marsaglia's polar method: a point uniform in the unit disc, origin excluded
    x1 = 2.0 * random_double() - 1.0;
    x2 = 2.0 * random_double() - 1.0;
    r2 = x1 * x1 + x2 * x2;
  } while (r2 >= 1.0 || r2 == 0.0);
  const double f = std::sqrt(-2.0 * std::log(r2) / r2);
  gauss_ = f * x1;  // NumPy returns the x2 value first and keeps this one for the next call
  has_gauss_ = true;
  return f * x2;
}

// ---------------------------------------------------------------- helpers

double erfinv(double y) {
  if (std::isnan(y) || y < -1 || y > 1) return std::numeric_limits<double>::quiet_NaN();
  if (y == 1) return std::numeric_limits<double>::infinity();
  if (y == -1) return -std::numeric_limits<double>::infinity();
  if (y == 0) return y;
  // Winitzki's closed-form approximation (~2e-3) as the start, then Newton on erf(x) = y.
  const double a = 0.147, ln = std::log1p(-y * y);
  const double t = 2.0 / (M_PI * a) + ln / 2.0;
  double x = std::copysign(std::sqrt(std::sqrt(t * t - ln / a) - t), y);
  for (int i = 0; i < 8; ++i) {
    const double step = (std::erf(x) - y) / (2.0 / std::sqrt(M_PI) * std::exp(-x * x));
    x -= step;
    if (std::fabs(step) <= 1e-17 * std::fabs(x)) break;
  }
  return x;
}

std::vector<float> cow_gaussian_taps(double sigma, double max_sigma) {
  // Mirrors the float32 arithmetic of the reference: x is float32 and the float64 sigma
  // terms are rounded to float32 when they meet the float32 array (NumPy 1.x casting).
  const int half = static_cast<int>(std::nearbyint(max_sigma * 3)) * 2 + 1;
  const float variance = static_cast<float>(sigma * sigma);
  const float norm = static_cast<float>(sigma * std::sqrt(2.0 * M_PI));
  std::vector<float> taps(2 * half + 1);
  for (int i = -half; i <= half; ++i) {
    const float x = static_cast<float>(i);
    taps[i + half] = std::exp(-0.5f * (x * x) / variance) / norm;
  }
  return taps;
}

double numpy_pairwise_sum(const double* a, std::size_t n) {
  if (n < 8) {
    double s = 0.;
    for (std::size_t i = 0; i < n; ++i) s += a[i];
    return s;
  }
  if (n <= 128) {  // eight interleaved partial sums, combined as a tree
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j];
    std::size_t i = 8;
    for (; i < n - (n % 8); i += 8)
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) s += a[i];
    return s;
  }
  std::size_t half = n / 2;
  half -= half % 8;
  return numpy_pairwise_sum(a, half) + numpy_pairwise_sum(a + half, n - half);
}

namespace {

// "same"-size zero-padded convolution along rows (horizontal) of a CV_64F matrix.
cv::Mat convolve_rows(const cv::Mat& src, const std::vector<float>& taps) {
  const int half = static_cast<int>(taps.size() / 2);
  cv::Mat out(src.size(), CV_64F);
  for (int r = 0; r < src.rows; ++r) {
    const double* in = src.ptr<double>(r);
    double* o = out.ptr<double>(r);
    for (int c = 0; c < src.cols; ++c) {
      double s = 0;
      for (int k = 0; k < src.cols; ++k) {
        const int offset = c - k;
        if (offset >= -half && offset <= half) s += in[k] * double(taps[offset + half]);
      }
      o[c] = s;
    }
  }
  return out;
}

}  // namespace

CowMaskDraw draw_cow_mask(int height, int width, LegacyRandomState& rng, const CowMaskParams& params) {
  CowMaskDraw d;
  d.proportion = rng.uniform(params.proportion_min, params.proportion_max);
  d.tau = erfinv(2 * d.proportion - 1) * std::sqrt(2.0);
  d.sigma = std::exp(rng.uniform(std::log(params.sigma_min), std::log(params.sigma_max)));
  d.noise.create(height, width, CV_64F);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) d.noise.at<double>(r, c) = rng.standard_normal();

  // Separable blur: along each row first, then along each column (via the transpose).
  const auto taps = cow_gaussian_taps(d.sigma, params.max_sigma);
  const cv::Mat horizontal = convolve_rows(d.noise, taps);
  d.smooth = convolve_rows(cv::Mat(horizontal.t()), taps).t();

  const std::size_t n = std::size_t(height) * width;
  const double* s = d.smooth.ptr<double>();
  const double mean = numpy_pairwise_sum(s, n) / double(n);
  std::vector<double> squared(n);
  for (std::size_t i = 0; i < n; ++i) squared[i] = (s[i] - mean) * (s[i] - mean);
  const double stddev = std::sqrt(numpy_pairwise_sum(squared.data(), n) / double(n));
  d.threshold = d.tau * stddev + mean;

  d.mask.create(height, width, CV_32F);
  for (std::size_t i = 0; i < n; ++i) d.mask.ptr<float>()[i] = s[i] <= d.threshold ? 1.0f : 0.0f;
  return d;
}

cv::Mat cow_mask(int height, int width, LegacyRandomState& rng, const CowMaskParams& params) {
  return draw_cow_mask(height, width, rng, params).mask;
}

}  // namespace dytanvo
