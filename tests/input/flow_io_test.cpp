// Flow .npy files (byte-compared with np.save) and the visflow colour image.
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dytanvo/output/flow_io.h"
#include "dytanvo/input/input_error.h"
#include "input_fixtures.h"

namespace dytanvo {
namespace {

std::string file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(FlowFiles, StemIsSixDigitZeroPadded) {
  EXPECT_EQ(flow_file_stem(0), "000000");
  EXPECT_EQ(flow_file_stem(42), "000042");
  EXPECT_EQ(flow_file_stem(1234567), "1234567");
}

TEST(FlowFiles, NpyFilesAreByteIdenticalToNumpySave) {
  const auto dir = test::scratch_dir("npy");
  int i = 0;
  for (const auto& shape_json : test::read_json("npy_shapes.json")) {
    std::vector<int64_t> shape;
    int64_t count = 1;
    for (int64_t d : shape_json) shape.push_back(d), count *= d;
    std::vector<float> data(static_cast<size_t>(count));
    for (int64_t k = 0; k < count; ++k) data[k] = float(k) * 0.5f - 1;
    const std::string path = (dir / ("s" + std::to_string(i) + ".npy")).string();
    write_npy_float32(path, data.data(), shape);
    EXPECT_EQ(file_bytes(path), file_bytes(test::fixture_path("shape" + std::to_string(i) + ".npy")))
        << shape_json.dump();
    EXPECT_EQ(npy_header_float32(shape).size() % 64, 0u);
    ++i;
  }
}

TEST(FlowFiles, FlowNpyIsNetworkFlowTimes20InHwc) {
  const auto file = weights::SafetensorsFile::open(test::fixture_path("flow.safetensors"));
  const cv::Mat planes = test::tensor_mat(file, "planes", true);  // [2*112, 160]
  const cv::Mat flow = flow_from_network_planes(planes.ptr<float>(), 112, 160);
  EXPECT_EQ(test::compare(flow, test::tensor_mat(file, "flow")).count, 0u);
  const auto dir = test::scratch_dir("flownpy");
  const std::string path = (dir / (flow_file_stem(0) + ".npy")).string();
  write_flow_npy(path, flow);
  EXPECT_EQ(file_bytes(path), file_bytes(test::fixture_path("flow_ref.npy")));
  EXPECT_THROW(write_flow_npy((dir / "missing" / "x.npy").string(), flow), InputError);
}

TEST(FlowFiles, VisflowMatchesTheReference) {
  const auto file = weights::SafetensorsFile::open(test::fixture_path("flow.safetensors"));
  const cv::Mat flow = test::tensor_mat(file, "flow");
  const cv::Mat expected_hsv = test::tensor_mat(file, "hsv");
  const auto d = test::compare(flow_to_hsv(flow), expected_hsv);
  EXPECT_EQ(d.count, 0u) << "max " << d.max;

  const auto dir = test::scratch_dir("flowpng");
  const std::string path = (dir / "000000.png").string();
  write_flow_png(path, flow);
  cv::Mat expected_bgr;
  cv::cvtColor(expected_hsv, expected_bgr, cv::COLOR_HSV2BGR);
  EXPECT_EQ(test::compare(cv::imread(path), expected_bgr).count, 0u);
  EXPECT_THROW(write_flow_png((dir / "missing" / "x.png").string(), flow), InputError);
}

TEST(FlowFiles, ZeroFlowIsWhite) {
  const cv::Mat bgr = flow_to_bgr(cv::Mat(2, 2, CV_32FC2, cv::Scalar::all(0)));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
}

}  // namespace
}  // namespace dytanvo
