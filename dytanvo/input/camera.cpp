#include "dytanvo/input/camera.h"

#include <cerrno>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "dytanvo/input/input_error.h"

namespace dytanvo {
namespace {

std::string trim(std::string_view s) {
  const char* ws = " \t\r\n\f\v";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  const size_t e = s.find_last_not_of(ws);
  return std::string(s.substr(b, e - b + 1));
}

// A whole token as a double (strtod syntax); nullopt if anything is left over.
std::optional<double> parse_double(const std::string& token) {
  if (token.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size() || errno == ERANGE) return std::nullopt;
  return v;
}

std::vector<std::string> split_whitespace(std::string_view s) {
  std::vector<std::string> out;
  std::istringstream in{std::string(s)};
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

}  // namespace

const std::vector<std::string>& dataset_preset_names() {
  static const std::vector<std::string> names = {"kitti", "airdos", "rs_d435", "sceneflow",
                                                 "commaai", "tartanair"};
  return names;
}

Intrinsics dataset_intrinsics(std::string_view preset, bool is_15mm) {
  // Values exactly as Datasets/utils.py dataset_intrinsics writes them.
  if (preset == "kitti") return {707.0912, 707.0912, 601.8873, 183.1104, std::nullopt};
  if (preset == "airdos") return {772.54834, 772.54834, 320.0, 180.0, 1.0};
  if (preset == "rs_d435")
    return {384.5080871582031, 384.5080871582031, 316.88897705078125, 240.05723571777344, 0.05};
  if (preset == "sceneflow") {
    const double f = is_15mm ? 450.0 : 1050.0;
    return {f, f, 479.5, 269.5, 0.5};
  }
  if (preset == "tartanair") return {320.0, 320.0, 320.0, 240.0, 1.0};
  if (preset == "commaai") return {910.0, 910.0, 582.0, 437.0, 1.0};
  std::string known;
  for (const auto& n : dataset_preset_names()) {
    if (!known.empty()) known += '|';
    known += n;
  }
  throw InputError("unknown dataset preset '" + std::string(preset) + "' (expected " + known + ")");
}

bool path_says_15mm(std::string_view frames_path) {
  return frames_path.find("15mm") != std::string_view::npos;
}

Intrinsics parse_intrinsics_option(std::string_view text) {
  const std::string usage = "--intrinsics expects fx,fy,cx,cy (four numbers, fx and fy > 0), got '" +
                            std::string(text) + "'";
  std::vector<double> values;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    const std::string field = trim(text.substr(start, comma == std::string_view::npos ? comma : comma - start));
    const auto v = parse_double(field);
    if (!v || !std::isfinite(*v)) throw InputError(usage + ": '" + field + "' is not a finite number");
    values.push_back(*v);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (values.size() != 4)
    throw InputError(usage + ": " + std::to_string(values.size()) + " values");
  if (values[0] <= 0 || values[1] <= 0) throw InputError(usage + ": focal lengths must be > 0");
  return {values[0], values[1], values[2], values[3], std::nullopt};
}

Intrinsics parse_kitti_calibration(std::string_view contents, const std::string& source_name) {
  // Like load_kiiti_intrinsics: "key: floats..." per line, a later key replaces an earlier one,
  // lines whose values are not all numbers (the date lines) are skipped. The reference crashes
  // on a line without ':' (blank lines included); those are skipped here.
  std::map<std::string, std::vector<double>> rows;
  std::istringstream in{std::string(contents)};
  for (std::string line; std::getline(in, line);) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::vector<double> numbers;
    bool all_numbers = true;
    for (const auto& token : split_whitespace(std::string_view(line).substr(colon + 1))) {
      const auto v = parse_double(token);
      if (!v) { all_numbers = false; break; }
      numbers.push_back(*v);
    }
    if (all_numbers) rows[line.substr(0, colon)] = std::move(numbers);
  }
  auto projection = [&](const char* key) -> const std::vector<double>& {
    const auto it = rows.find(key);
    if (it == rows.end())
      throw InputError(source_name + ": KITTI calibration has no '" + key + ":' line");
    if (it->second.size() != 12)
      throw InputError(source_name + ": KITTI calibration '" + key + "' has " +
                       std::to_string(it->second.size()) + " values, expected 12 (3x4)");
    // strtod reads "nan" and "inf" as numbers: a calibration holding them is refused here, not
    // carried into the intrinsics or the baseline.
    for (size_t i = 0; i < it->second.size(); ++i)
      if (!std::isfinite(it->second[i]))
        throw InputError(source_name + ": KITTI calibration '" + key + "' value " + std::to_string(i + 1) +
                         " of 12 is not finite (" + std::to_string(it->second[i]) + ")");
    return it->second;
  };
  const auto& p2 = projection("P2");  // left colour camera: row-major 3x4
  const auto& p3 = projection("P3");  // right colour camera, only for the baseline
  if (!(p2[0] > 0) || !(p2[5] > 0))
    throw InputError(source_name + ": KITTI calibration P2 has a non-positive focal length");
  if (!(p3[0] > 0)) throw InputError(source_name + ": KITTI calibration P3 has a non-positive focal length");
  return Intrinsics{p2[0], p2[5], p2[2], p2[6], p2[3] / p2[0] - p3[3] / p3[0]};
}

Intrinsics read_kitti_calibration(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError("KITTI calibration '" + path + "' is a folder; expected its calib.txt file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open KITTI calibration file '" + path + "'");
  std::ostringstream contents;
  contents << f.rdbuf();
  return parse_kitti_calibration(contents.str(), path);
}

cv::Mat make_intrinsics_layer(int raw_width, int raw_height, const Intrinsics& k) {
  // NumPy 1.x casts the Python-float intrinsics to float32 against the float32 grid, so the
  // whole expression is float32 in the order (u - cx + 0.5) / fx.
  const float fx = static_cast<float>(k.fx), fy = static_cast<float>(k.fy);
  const float cx = static_cast<float>(k.cx), cy = static_cast<float>(k.cy);
  cv::Mat layer(raw_height, raw_width, CV_32FC2);
  for (int v = 0; v < raw_height; ++v) {
    auto* row = layer.ptr<cv::Vec2f>(v);
    const float ray_y = (static_cast<float>(v) - cy + 0.5f) / fy;
    for (int u = 0; u < raw_width; ++u) row[u] = {(static_cast<float>(u) - cx + 0.5f) / fx, ray_y};
  }
  return layer;
}

cv::Mat downscale_by_4(const cv::Mat& src) {
  cv::Mat out;
  cv::resize(src, out, cv::Size(0, 0), 0.25, 0.25, cv::INTER_LINEAR);
  return out;
}

cv::Mat network_intrinsics_layer(const Intrinsics& k, const FrameGeometry& geometry) {
  const cv::Mat raw = make_intrinsics_layer(geometry.raw.width, geometry.raw.height, k);
  return downscale_by_4(apply_geometry(raw, geometry));
}

}  // namespace dytanvo
