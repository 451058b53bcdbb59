#include "dytanvo/output/flow_io.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dytanvo/input/input_error.h"

namespace dytanvo {

std::string flow_file_stem(std::size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu", index);
  return buf;
}

std::string npy_header_float32(const std::vector<int64_t>& shape) {
  // The dict text exactly as np.save (NumPy 1.24) writes it: sorted keys, the shape as a
  // Python tuple repr, then spare spaces that let the first axis grow to 21 digits.
  std::string shape_repr = "(";
  for (size_t i = 0; i < shape.size(); ++i) shape_repr += (i ? ", " : "") + std::to_string(shape[i]);
  shape_repr += shape.size() == 1 ? ",)" : ")";
  std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape_repr + ", }";
  if (!shape.empty()) dict += std::string(21 - std::to_string(shape[0]).size(), ' ');

  // Magic (6) + version (2) + uint16 length (2) + dict + padding + '\n' is a multiple of 64.
  const size_t prefix = 10, with_newline = dict.size() + 1;
  const size_t padding = 64 - (prefix + with_newline) % 64;  // a full 64 when already aligned
  const size_t header_len = with_newline + padding;
  if (header_len > 65535) throw InputError("npy header too long");
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header_len & 0xFF);
  out += static_cast<char>(header_len >> 8);
  out += dict + std::string(padding, ' ') + "\n";
  return out;
}

void write_npy_float32(const std::string& path, const float* data, const std::vector<int64_t>& shape) {
  int64_t count = 1;
  for (int64_t d : shape) count *= d;
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  const std::string header = npy_header_float32(shape);
  f.write(header.data(), std::streamsize(header.size()));
  // Little-endian hosts only (x86-64, AArch64): the floats are written as they are in memory.
  f.write(reinterpret_cast<const char*>(data), std::streamsize(count * sizeof(float)));
  if (!f) throw InputError("cannot write '" + path + "'");
}

cv::Mat flow_from_network_planes(const float* planes, int height, int width) {
  cv::Mat flow(height, width, CV_32FC2);
  const size_t plane = size_t(height) * width;
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const size_t at = size_t(r) * width + c;
      flow.at<cv::Vec2f>(r, c) = {planes[at] * kFlowNorm, planes[plane + at] * kFlowNorm};
    }
  return flow;
}

void write_flow_npy(const std::string& path, const cv::Mat& flow) {
  CV_Assert(flow.type() == CV_32FC2);
  const cv::Mat contiguous = flow.isContinuous() ? flow : flow.clone();
  write_npy_float32(path, contiguous.ptr<float>(), {contiguous.rows, contiguous.cols, 2});
}

namespace {

float clip01(float v) { return v < 0.f ? 0.f : (v > 1.f ? 1.f : v); }

// np.remainder(x, 1) for float32: fmod, moved into [0, 1), zero made positive.
float remainder_one(float x) {
  float m = std::fmod(x, 1.0f);
  if (m != 0.f) {
    if (m < 0.f) m += 1.0f;
  } else {
    m = 0.f;
  }
  return m;
}

}  // namespace

cv::Mat flow_to_hsv(const cv::Mat& flow, float max_flow, float n) {
  CV_Assert(flow.type() == CV_32FC2);
  const float two_pi = static_cast<float>(2 * M_PI);
  cv::Mat hsv(flow.size(), CV_8UC3);
  for (int r = 0; r < flow.rows; ++r)
    for (int c = 0; c < flow.cols; ++c) {
      // Every step in float32, in the order of the NumPy expressions of visflow.
      const cv::Vec2f f = flow.at<cv::Vec2f>(r, c);
      float angle = std::atan2(f[1], f[0]);
      if (angle < 0) angle = angle + two_pi;
      const float magnitude = std::sqrt(f[0] * f[0] + f[1] * f[1]);
      const float hue = remainder_one((angle + 0.0f) / two_pi);
      const float saturation = magnitude / max_flow * n;
      const float value = (n - saturation) / n;
      // astype(np.uint8) truncates.
      hsv.at<cv::Vec3b>(r, c) = {static_cast<uint8_t>(clip01(hue) * 179.0f),
                                 static_cast<uint8_t>(clip01(saturation) * 255.0f),
                                 static_cast<uint8_t>(clip01(value) * 255.0f)};
    }
  return hsv;
}

cv::Mat flow_to_bgr(const cv::Mat& flow) {
  cv::Mat bgr;
  cv::cvtColor(flow_to_hsv(flow), bgr, cv::COLOR_HSV2BGR);
  return bgr;
}

void write_flow_png(const std::string& path, const cv::Mat& flow) {
  bool written = false;
  try {
    written = cv::imwrite(path, flow_to_bgr(flow));
  } catch (const cv::Exception& e) {
    throw InputError("cannot write '" + path + "': " + e.what());
  }
  if (!written) throw InputError("cannot write '" + path + "'");
}

}  // namespace dytanvo
