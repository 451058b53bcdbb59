// The trajectory plot: size, both trajectories drawn in their colours, legend/title present,
// PNG written and readable.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <gtest/gtest.h>

#include "dytanvo/eval/plot.h"
#include "dytanvo/eval/trajectory_io.h"
#include "eval_test_util.h"

namespace dytanvo {
namespace {

int countColour(const cv::Mat& img, const cv::Vec3b& colour) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) n += img.at<cv::Vec3b>(y, x) == colour;
  return n;
}

TEST(Plot, DrawsBothTrajectoriesAndWritesPng) {
  const std::vector<PoseQuat> gt = read_tartan_air_poses(testing::fixture("circle_gt.txt"));
  std::vector<PoseQuat> est = gt;
  for (PoseQuat& p : est) p.position *= 1.1;
  PlotOptions options;
  options.title = ate_title(0.12345);
  const cv::Mat img = plot_trajectories(gt, est, options);
  EXPECT_EQ(img.size(), cv::Size(800, 800));
  EXPECT_EQ(img.type(), CV_8UC3);
  EXPECT_GT(countColour(img, {14, 127, 255}), 500);  // the orange estimate
  EXPECT_GT(countColour(img, {0, 0, 0}), 1500);      // dashed GT, axes and text

  const auto dir = testing::scratchDir();
  write_trajectory_plot(dir / "trajectory.png", gt, est, options);
  const cv::Mat back = cv::imread((dir / "trajectory.png").string());
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0);
}

TEST(Plot, EstimateOnlyAndDegenerateInputs) {
  std::vector<PoseQuat> est(5);  // static: all at the origin
  EXPECT_NO_THROW(plot_trajectories({}, est));
  EXPECT_NO_THROW(plot_trajectories({}, {}));
  EXPECT_THROW(plot_trajectories({}, est, PlotOptions{100, 100}), std::invalid_argument);
}

TEST(Plot, TitleAndTicks) {
  EXPECT_EQ(ate_title(0.123456), "ATE 0.1235");
  EXPECT_EQ(nice_ticks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(nice_ticks(-0.3, 0.3, 6).size(), 7u);
  EXPECT_TRUE(nice_ticks(1, 1).empty());
}

}  // namespace
}  // namespace dytanvo
