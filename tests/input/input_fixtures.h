// Access to the fixtures written by make_input_fixtures.py (safetensors + JSON).
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "runtime/weights/safetensors.h"

namespace dytanvo::test {

inline std::string fixture_path(const std::string& name) { return std::string(INPUT_FIXTURE_DIR) + "/" + name; }

inline nlohmann::json read_json(const std::string& name) {
  std::ifstream f(fixture_path(name));
  return nlohmann::json::parse(f);
}

inline int cv_depth(weights::DType t) {
  switch (t) {
    case weights::DType::U8: return CV_8U;
    case weights::DType::F32: return CV_32F;
    case weights::DType::F64: return CV_64F;
    case weights::DType::I64: return -1;
    default: return -1;
  }
}

// A tensor of shape [H, W] or [H, W, C] as an HxW C-channel Mat (deep copy); [N] as N x 1.
// CHW tensors ([C, H, W] with the flag) come back as C stacked planes: (C*H) x W, 1 channel.
inline cv::Mat tensor_mat(const weights::SafetensorsFile& file, const std::string& name, bool planar = false) {
  const auto* t = file.find(name);
  if (!t) throw std::runtime_error("fixture tensor missing: " + name);
  const int depth = cv_depth(t->dtype);
  if (depth < 0) throw std::runtime_error("unsupported fixture dtype: " + name);
  const auto& s = t->shape;
  int rows = 1, cols = 1, channels = 1;
  if (s.size() == 1) rows = int(s[0]);
  else if (s.size() == 2) rows = int(s[0]), cols = int(s[1]);
  else if (s.size() == 3 && planar) rows = int(s[0] * s[1]), cols = int(s[2]);
  else if (s.size() == 3) rows = int(s[0]), cols = int(s[1]), channels = int(s[2]);
  else throw std::runtime_error("unsupported fixture rank: " + name);
  cv::Mat m(rows, cols, CV_MAKETYPE(depth, channels));
  if (m.total() * m.elemSize() != t->bytes.size()) throw std::runtime_error("fixture size: " + name);
  std::memcpy(m.data, t->bytes.data(), t->bytes.size());
  return m;
}

inline std::vector<double> tensor_doubles(const weights::SafetensorsFile& file, const std::string& name) {
  const cv::Mat m = tensor_mat(file, name);
  return std::vector<double>(m.ptr<double>(), m.ptr<double>() + m.total());
}

inline std::vector<int64_t> tensor_int64(const weights::SafetensorsFile& file, const std::string& name) {
  const auto* t = file.find(name);
  if (!t || t->dtype != weights::DType::I64) throw std::runtime_error("fixture tensor missing: " + name);
  std::vector<int64_t> v(t->numel());
  std::memcpy(v.data(), t->bytes.data(), t->bytes.size());
  return v;
}

// Number of elements that differ by more than `tolerance` (absolute), and the largest difference.
struct Difference {
  size_t count = 0;
  double max = 0;
};
inline Difference compare(const cv::Mat& a, const cv::Mat& b, double tolerance = 0) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.type(), b.type());
  Difference d;
  if (a.size() != b.size() || a.type() != b.type()) {
    d.count = size_t(-1);
    return d;
  }
  cv::Mat da, db;
  a.reshape(1).convertTo(da, CV_64F);
  b.reshape(1).convertTo(db, CV_64F);
  for (int r = 0; r < da.rows; ++r)
    for (int c = 0; c < da.cols; ++c) {
      const double diff = std::abs(da.at<double>(r, c) - db.at<double>(r, c));
      if (diff > tolerance || std::isnan(diff)) ++d.count;
      d.max = std::max(d.max, diff);
    }
  return d;
}

// A fresh empty folder under the test temp dir.
inline std::filesystem::path scratch_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() /
                 ("dytanvo_input_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace dytanvo::test
