// The iteration-0 "cow mask" (pipeline.md §8.2, Datasets/cowmask.py) and the NumPy legacy
// RandomState it draws from (Appendix C), so that `--seed S` reproduces
// numpy.random.seed(S) in the reference.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core.hpp>

namespace dytanvo {

// numpy.random.RandomState(seed): MT19937 seeded with init_genrand (std::mt19937 uses the
// same seeding and output), 53-bit doubles from two outputs, the cached polar Gaussian.
class LegacyRandomState {
 public:
  explicit LegacyRandomState(uint32_t seed) : mt_(seed) {}
  uint32_t next_uint32() { return static_cast<uint32_t>(mt_()); }
  double random_double();                 // random_sample()
  double uniform(double low, double high);  // uniform(low, high)
  double standard_normal();               // normal() with loc 0, scale 1

 private:
  std::mt19937 mt_;
  bool has_gauss_ = false;
  double gauss_ = 0.0;
};

struct CowMaskParams {
  double sigma_min = 20.0, sigma_max = 60.0;  // sigma is log-uniform in this range
  double max_sigma = 60.0;                    // fixes the kernel half-width
  double proportion_min = 0.3, proportion_max = 0.6;
};

// The intermediate values, exposed for tests.
struct CowMaskDraw {
  double proportion = 0;  // p
  double tau = 0;         // sqrt(2) * erfinv(2p - 1)
  double sigma = 0;
  cv::Mat noise;          // CV_64F h x w, N(0,1)
  cv::Mat smooth;         // CV_64F, separable Gaussian blur of the noise
  double threshold = 0;   // tau * std(smooth) + mean(smooth)
  cv::Mat mask;           // CV_32F, 1 where smooth <= threshold (dynamic / excluded)
};

// Draws p, sigma and the h*w normals in the reference's order from `rng`.
CowMaskDraw draw_cow_mask(int height, int width, LegacyRandomState& rng, const CowMaskParams& params = {});
// The mask alone (CV_32F, h x w, values 0/1), at the flow grid size h x w = H/4 x W/4.
cv::Mat cow_mask(int height, int width, LegacyRandomState& rng, const CowMaskParams& params = {});

// Inverse error function in double (Newton-refined to the accuracy of std::erf).
double erfinv(double y);
// The float32 taps of gaussian_kernels(sigma, max_sigma): 2*K+1 values for x = -K..K,
// K = round(3*max_sigma)*2 + 1.
std::vector<float> cow_gaussian_taps(double sigma, double max_sigma);
// NumPy's pairwise summation of contiguous float64 data (what .mean()/.std() use).
double numpy_pairwise_sum(const double* data, std::size_t n);

}  // namespace dytanvo
