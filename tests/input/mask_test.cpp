// Segmentation post-processing (pipeline.md 8.4) and the --save-mask PNGs.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "dytanvo/input/input_error.h"
#include "dytanvo/output/mask_io.h"
#include "dytanvo/input/mask_postprocess.h"
#include "input_fixtures.h"

namespace dytanvo {
namespace {

TEST(MaskPostprocess, MatchesTheReferenceChain) {
  const auto file = weights::SafetensorsFile::open(test::fixture_path("postprocess.safetensors"));
  const auto fixture = test::read_json("postprocess.json");  // outlives the loop over its cases
  for (const auto& c : fixture["cases"]) {
    const std::string name = c["name"];
    const cv::Mat logits = test::tensor_mat(file, name + ".logits");
    const cv::Size raw(c["raw"][0], c["raw"][1]);
    const double thr = c["threshold"];
    // The binary mask: a pixel could only flip if its probability were within an ulp of thr.
    const auto db = test::compare(binary_mask_at_raw_size(logits, raw, thr), test::tensor_mat(file, name + ".binary"));
    EXPECT_LE(db.count, 2u) << name;
    const FrameGeometry g = plan_geometry(raw, {c["size"][0], c["size"][1]}, c["kitti"]);
    const cv::Mat mask = postprocess_segmentation(logits, g, thr);
    ASSERT_EQ(mask.size(), cv::Size(160, 112)) << name;
    ASSERT_EQ(mask.type(), CV_32F);
    const auto dm = test::compare(mask, test::tensor_mat(file, name + ".mask"), 1e-6);
    EXPECT_LE(dm.count, 2u) << name << " max " << dm.max;
    double lo, hi;
    cv::minMaxLoc(mask, &lo, &hi);
    EXPECT_GE(lo, 0.0);
    EXPECT_LE(hi, 1.0);
  }
}

TEST(MaskPostprocess, PureCropGivesQuarterSteps) {
  // 640x480 raw: crop only, so the x1/4 step averages 2x2 binary pixels.
  cv::Mat logits(576, 768, CV_32F);
  cv::randu(logits, -5, 5);
  const cv::Mat m = postprocess_segmentation(logits, plan_geometry({640, 480}, {}, false), 0.7);
  for (int i = 0; i < int(m.total()); ++i) {
    const float v = m.ptr<float>()[i] * 4;
    EXPECT_EQ(v, std::round(v));
  }
}

TEST(MaskFiles, PngIs255WhereMasked) {
  cv::Mat m = (cv::Mat_<float>(2, 3) << 0.f, 0.25f, 1.f, -0.f, 0.75f, 0.f);
  const cv::Mat png = mask_to_png_image(m);
  const cv::Mat expected = (cv::Mat_<uint8_t>(2, 3) << 0, 255, 255, 0, 255, 0);
  EXPECT_EQ(cv::countNonZero(png != expected), 0);
  const auto dir = test::scratch_dir("mask");
  const std::string path = (dir / "000000.png").string();
  write_mask_png(path, m);
  const cv::Mat back = cv::imread(path, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(back != expected), 0);
  EXPECT_THROW(write_mask_png((dir / "missing" / "x.png").string(), m), InputError);
  const float planes[6] = {0, 1, 0, 1, 0, 1};
  EXPECT_EQ(mask_from_planes(planes, 2, 3).at<float>(1, 2), 1.f);
}

}  // namespace
}  // namespace dytanvo
