// exp and log in float32, Cephes-style (range reduction with a split ln 2 + minimax polynomial,
// about 1 ulp) with IEEE special cases handled explicitly, so their accuracy and their
// NaN/Inf/zero behaviour do not depend on the driver's built-ins (whose exp/log precision Vulkan
// leaves at 3 + 2|x| ulp and whose results at 0, Inf and NaN it leaves undefined).
#define kInf uintBitsToFloat(0x7f800000u)
#define kNaN uintBitsToFloat(0x7fc00000u)

float pow2(int e) { return uintBitsToFloat(uint(e + 127) << 23); }  // e in [-126, 127]

float exp_f32(float x) {
  if (isnan(x)) return x;
  if (x >= 88.72283935546875) return kInf;  // first float above ln(FLT_MAX)
  if (x < -104.0) return 0.0;
  const float k = floor(x * 1.44269504088896341 + 0.5);
  precise float r = x - k * 0.693359375;
  r = r - k * -2.12194440e-4;
  const float z = r * r;
  float q = 1.9875691500e-4;
  q = q * r + 1.3981999507e-3;
  q = q * r + 8.3334519073e-3;
  q = q * r + 4.1665795894e-2;
  q = q * r + 1.6666665459e-1;
  q = q * r + 5.0000001201e-1;
  const float e = q * z + r + 1.0;
  const int n = int(k), n1 = n / 2;
  return e * pow2(n1) * pow2(n - n1);
}

float log_f32(float x) {
  if (isnan(x)) return x;
  if (x < 0.0) return kNaN;
  if (x == 0.0) return -kInf;
  if (isinf(x)) return x;
  int ex;
  float m = frexp(x, ex);  // m in [0.5, 1)
  if (m < 0.707106781186547524) {
    ex -= 1;
    m = m + m - 1.0;
  } else {
    m = m - 1.0;
  }
  const float z = m * m;
  float q = 7.0376836292e-2;
  q = q * m - 1.1514610310e-1;
  q = q * m + 1.1676998740e-1;
  q = q * m - 1.2420140846e-1;
  q = q * m + 1.4249322787e-1;
  q = q * m - 1.6668057665e-1;
  q = q * m + 2.0000714765e-1;
  q = q * m - 2.4999993993e-1;
  q = q * m + 3.3333331174e-1;
  const float fe = float(ex);
  precise float s = q * m * z;
  s = s + fe * -2.12194440e-4;
  s = s - 0.5 * z;
  s = m + s;
  s = s + fe * 0.693359375;
  return s;
}
