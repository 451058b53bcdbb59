#include "dytanvo/eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace dytanvo {
namespace {

const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kOrange(14, 127, 255);  // matplotlib's #ff7f0e, BGR
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.5;

struct Bounds {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  void add(const Eigen::Vector3d& p) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return;
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x()), y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  bool empty() const { return !(x0 <= x1); }
};

// World (metres) to pixels with one scale for both axes, centred in the plot area.
struct Mapping {
  cv::Rect area;
  double cx, cy, pixels_per_metre;
  cv::Point2d to_pixel(double x, double y) const {
    return {area.x + area.width / 2.0 + (x - cx) * pixels_per_metre, area.y + area.height / 2.0 - (y - cy) * pixels_per_metre};
  }
  double world_x(double px) const { return cx + (px - area.x - area.width / 2.0) / pixels_per_metre; }
  double world_y(double py) const { return cy - (py - area.y - area.height / 2.0) / pixels_per_metre; }
};

Bounds bounds_of(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est) {
  Bounds b;
  for (const PoseQuat& p : gt) b.add(p.position);
  for (const PoseQuat& p : est) b.add(p.position);
  if (b.empty()) b = Bounds{-1, 1, -1, 1};
  return b;
}

Mapping make_mapping(const Bounds& b, const cv::Rect& area) {
  // 5 % margin like matplotlib, and at least 1 m so a static trajectory is still drawable.
  const double span = std::max({b.x1 - b.x0, b.y1 - b.y0, 1e-9}) * 1.1;
  const double span_x = std::max(span * area.width / std::max(area.width, area.height), 1.0);
  const double span_y = std::max(span * area.height / std::max(area.width, area.height), 1.0);
  const double ppm = std::min(area.width / span_x, area.height / span_y);
  return {area, (b.x0 + b.x1) / 2, (b.y0 + b.y1) / 2, ppm};
}

std::string tick_label(double value, double step) {
  char buffer[32];
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, std::abs(value) < step * 1e-6 ? 0.0 : value);
  return buffer;
}

void draw_centred_text(cv::Mat& img, const std::string& text, cv::Point centre, double scale = kFontScale, int thickness = 1) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  cv::putText(img, text, {centre.x - size.width / 2, centre.y + size.height / 2}, kFont, scale, kBlack, thickness, cv::LINE_AA);
}

// OpenCV cannot rotate text, so the y label is drawn on its own image and turned by 90°.
void draw_vertical_text(cv::Mat& img, const std::string& text, cv::Point centre) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, kFontScale, 1, &baseline);
  cv::Mat label(size.height + baseline + 4, size.width + 4, CV_8UC3, kWhite);
  cv::putText(label, text, {2, size.height + 2}, kFont, kFontScale, kBlack, 1, cv::LINE_AA);
  cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect target(centre.x - label.cols / 2, centre.y - label.rows / 2, label.cols, label.rows);
  if ((target & cv::Rect(0, 0, img.cols, img.rows)) == target) label.copyTo(img(target));
}

void draw_axes(cv::Mat& img, const Mapping& m) {
  const cv::Rect& a = m.area;
  const std::vector<double> xs = nice_ticks(m.world_x(a.x), m.world_x(a.x + a.width));
  const std::vector<double> ys = nice_ticks(m.world_y(a.y + a.height), m.world_y(a.y));
  const double x_step = xs.size() > 1 ? xs[1] - xs[0] : 1, y_step = ys.size() > 1 ? ys[1] - ys[0] : 1;
  for (double x : xs) {
    const int px = static_cast<int>(std::lround(m.to_pixel(x, 0).x));
    cv::line(img, {px, a.y}, {px, a.y + a.height}, kGrid, 1);
    cv::line(img, {px, a.y + a.height}, {px, a.y + a.height + 5}, kBlack, 1);
    draw_centred_text(img, tick_label(x, x_step), {px, a.y + a.height + 16}, 0.4);
  }
  for (double y : ys) {
    const int py = static_cast<int>(std::lround(m.to_pixel(0, y).y));
    cv::line(img, {a.x, py}, {a.x + a.width, py}, kGrid, 1);
    cv::line(img, {a.x - 5, py}, {a.x, py}, kBlack, 1);
    int baseline = 0;
    const std::string label = tick_label(y, y_step);
    const cv::Size size = cv::getTextSize(label, kFont, 0.4, 1, &baseline);
    cv::putText(img, label, {a.x - 8 - size.width, py + size.height / 2}, kFont, 0.4, kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(img, a, kBlack, 1);
  draw_centred_text(img, "x (m)", {a.x + a.width / 2, a.y + a.height + 38});
  draw_vertical_text(img, "y (m)", {a.x - 58, a.y + a.height / 2});
}

std::vector<cv::Point2d> pixel_path(const std::vector<PoseQuat>& poses, const Mapping& m) {
  std::vector<cv::Point2d> path;
  for (const PoseQuat& p : poses)
    if (std::isfinite(p.position.x()) && std::isfinite(p.position.y())) path.push_back(m.to_pixel(p.position.x(), p.position.y()));
  return path;
}

cv::Point fixed_point(const cv::Point2d& p) { return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))}; }

void draw_solid(cv::Mat& img, const std::vector<cv::Point2d>& path, const cv::Scalar& colour) {
  for (std::size_t i = 1; i < path.size(); ++i) cv::line(img, fixed_point(path[i - 1]), fixed_point(path[i]), colour, 2, cv::LINE_AA);
}

// Dashes follow the arc length of the whole path, so short steps still show a dash pattern.
void draw_dashed(cv::Mat& img, const std::vector<cv::Point2d>& path, const cv::Scalar& colour) {
  constexpr double dash = 9, gap = 6;
  double phase = 0;  // position within the current dash+gap period
  for (std::size_t i = 1; i < path.size(); ++i) {
    const cv::Point2d a = path[i - 1], d = path[i] - a;
    const double length = std::hypot(d.x, d.y);
    double s = 0;
    while (s < length) {
      const bool on = phase < dash;
      const double run = std::min(length - s, on ? dash - phase : dash + gap - phase);
      if (on) cv::line(img, fixed_point(a + d * (s / length)), fixed_point(a + d * ((s + run) / length)), colour, 2, cv::LINE_AA);
      s += run;
      phase = std::fmod(phase + run, dash + gap);
    }
  }
}

void draw_legend(cv::Mat& img, const cv::Rect& area, const std::vector<std::pair<std::string, bool>>& entries) {
  if (entries.empty()) return;
  int width = 0, baseline = 0;
  for (const auto& [label, dashed] : entries) width = std::max(width, cv::getTextSize(label, kFont, kFontScale, 1, &baseline).width);
  const cv::Rect box(area.x + area.width - width - 62, area.y + 8, width + 54, 22 * static_cast<int>(entries.size()) + 8);
  cv::rectangle(img, box, kWhite, cv::FILLED);
  cv::rectangle(img, box, cv::Scalar(180, 180, 180), 1);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const auto& [label, dashed] = entries[k];
    const int y = box.y + 15 + 22 * static_cast<int>(k);
    const std::vector<cv::Point2d> sample{{box.x + 8.0, y * 1.0}, {box.x + 38.0, y * 1.0}};
    dashed ? draw_dashed(img, sample, kBlack) : draw_solid(img, sample, kOrange);
    cv::putText(img, label, {box.x + 46, y + 5}, kFont, kFontScale, kBlack, 1, cv::LINE_AA);
  }
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {};
  const double raw_step = (hi - lo) / std::max(target, 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw_step)));
  double step = magnitude;
  for (double factor : {1.0, 2.0, 5.0, 10.0})
    if (factor * magnitude >= raw_step) { step = factor * magnitude; break; }
  std::vector<double> ticks;
  // Tick k is k·step; the tolerance keeps ticks that sit on the range ends despite rounding.
  const double first = std::ceil(lo / step - 1e-9), last = std::floor(hi / step + 1e-9);
  for (double k = first; k <= last; ++k) ticks.push_back(k * step);
  return ticks;
}

std::string ate_title(double ate) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "ATE %.4f", ate);
  return buffer;
}

cv::Mat plot_trajectories(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est, const PlotOptions& options) {
  if (options.width < 200 || options.height < 200) throw std::invalid_argument("plot_trajectories: image smaller than 200x200");
  cv::Mat img(options.height, options.width, CV_8UC3, kWhite);
  const cv::Rect area(80, 40, options.width - 100, options.height - 100);
  const Mapping mapping = make_mapping(bounds_of(gt, est), area);
  draw_axes(img, mapping);
  cv::Mat plot_area = img(area);  // clip the trajectories to the axes box
  Mapping local = mapping;
  local.area = cv::Rect(0, 0, area.width, area.height);
  draw_dashed(plot_area, pixel_path(gt, local), kBlack);
  draw_solid(plot_area, pixel_path(est, local), kOrange);
  std::vector<std::pair<std::string, bool>> legend;
  if (!gt.empty()) legend.emplace_back(options.gt_label, true);
  if (!est.empty()) legend.emplace_back(options.est_label, false);
  draw_legend(img, area, legend);
  if (!options.title.empty()) draw_centred_text(img, options.title, {options.width / 2, 20}, 0.6);
  return img;
}

void write_trajectory_plot(const std::filesystem::path& file, const std::vector<PoseQuat>& gt,
                         const std::vector<PoseQuat>& est, const PlotOptions& options) {
  const cv::Mat img = plot_trajectories(gt, est, options);
  if (!cv::imwrite(file.string(), img)) throw std::runtime_error(file.string() + ": could not write the plot");
}

}  // namespace dytanvo
