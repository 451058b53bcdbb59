// Intrinsics presets, --intrinsics parsing, KITTI calib.txt and the intrinsics layer.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "dytanvo/input/camera.h"
#include "dytanvo/input/frames.h"
#include "dytanvo/input/input_error.h"
#include "input_fixtures.h"

namespace dytanvo {
namespace {

TEST(CameraPresets, MatchTheReferenceTable) {
  const Intrinsics t = dataset_intrinsics("tartanair");
  EXPECT_EQ(t.fx, 320.0); EXPECT_EQ(t.fy, 320.0); EXPECT_EQ(t.cx, 320.0); EXPECT_EQ(t.cy, 240.0);
  EXPECT_EQ(t.baseline, 1.0);
  const Intrinsics k = dataset_intrinsics("kitti");
  EXPECT_EQ(k.fx, 707.0912); EXPECT_EQ(k.cx, 601.8873); EXPECT_EQ(k.cy, 183.1104);
  EXPECT_FALSE(k.baseline.has_value());
  EXPECT_EQ(dataset_intrinsics("airdos").fx, 772.54834);
  EXPECT_EQ(dataset_intrinsics("airdos").cy, 180.0);
  EXPECT_EQ(dataset_intrinsics("rs_d435").cx, 316.88897705078125);
  EXPECT_EQ(dataset_intrinsics("rs_d435").baseline, 0.05);
  EXPECT_EQ(dataset_intrinsics("commaai").cy, 437.0);
  EXPECT_EQ(dataset_intrinsics("sceneflow").fx, 1050.0);
  EXPECT_EQ(dataset_intrinsics("sceneflow", true).fy, 450.0);
  EXPECT_EQ(dataset_intrinsics("sceneflow").baseline, 0.5);
  EXPECT_EQ(dataset_preset_names().size(), 6u);
  EXPECT_TRUE(path_says_15mm("/data/driving/15mm_focallength/left"));
  EXPECT_FALSE(path_says_15mm("/data/driving/35mm/left"));
}

TEST(CameraPresets, UnknownNameIsAnError) {
  EXPECT_THROW(dataset_intrinsics("euroc"), InputError);
  EXPECT_THROW(dataset_intrinsics("KITTI"), InputError);
}

TEST(IntrinsicsOption, ParsesFourNumbers) {
  const Intrinsics k = parse_intrinsics_option("718.856, 718.856,607.1928 ,185.2157");
  EXPECT_EQ(k.fx, 718.856); EXPECT_EQ(k.fy, 718.856); EXPECT_EQ(k.cx, 607.1928); EXPECT_EQ(k.cy, 185.2157);
  EXPECT_FALSE(k.baseline.has_value());
  EXPECT_EQ(parse_intrinsics_option("1e3,2e3,-5,0").cx, -5.0);
}

TEST(IntrinsicsOption, RejectsMalformedText) {
  for (const char* bad : {"", "320", "320,320,320", "320,320,320,240,1", "a,320,320,240", "320,,320,240",
                          "320,320,320,240,", "0,320,320,240", "320,-1,320,240", "nan,320,320,240",
                          "inf,320,320,240", "320,320,1e999,240", "320;320;320;240", "320 320 320 240"}) {
    EXPECT_THROW(parse_intrinsics_option(bad), InputError) << bad;
  }
  try {
    parse_intrinsics_option("1,2,x,4");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fx,fy,cx,cy"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'x'"), std::string::npos) << e.what();
  }
}

// The layout of KITTI odometry calib.txt (values of sequence 00 style).
constexpr const char* kCalib =
    "P0: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 0.000000000000e+00 "
    "7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 0.000000000000e+00\n"
    "calib_time: 09-Jan-2012 14:00:15\n"
    "P2: 7.070912000000e+02 0.000000000000e+00 6.018873000000e+02 4.688783000000e+01 0.000000000000e+00 "
    "7.070912000000e+02 1.831104000000e+02 1.178601000000e-01 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 6.203223000000e-03\n"
    "P3: 7.070912000000e+02 0.000000000000e+00 6.018873000000e+02 -3.334597000000e+02 0.000000000000e+00 "
    "7.070912000000e+02 1.831104000000e+02 1.930130000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 3.318498000000e-03\n"
    "\n"
    "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02\n";

TEST(KittiCalibration, UsesP2AndBaselineFromP2P3) {
  const Intrinsics k = parse_kitti_calibration(kCalib, "calib.txt");
  EXPECT_EQ(k.fx, 707.0912);
  EXPECT_EQ(k.fy, 707.0912);
  EXPECT_EQ(k.cx, 601.8873);
  EXPECT_EQ(k.cy, 183.1104);
  ASSERT_TRUE(k.baseline.has_value());
  EXPECT_EQ(*k.baseline, 46.88783 / 707.0912 - (-333.4597) / 707.0912);
  EXPECT_NEAR(*k.baseline, 0.5379, 1e-4);  // ~0.54 m as the spec says
}

TEST(KittiCalibration, ReadsAFile) {
  const auto dir = test::scratch_dir("calib");
  const auto path = (dir / "calib.txt").string();
  std::ofstream(path) << kCalib;
  EXPECT_EQ(read_kitti_calibration(path).cx, 601.8873);
  EXPECT_THROW(read_kitti_calibration((dir / "missing.txt").string()), InputError);
}

TEST(KittiCalibration, MissingOrMalformedMatricesAreErrors) {
  EXPECT_THROW(parse_kitti_calibration("P0: 1 2 3 4 5 6 7 8 9 10 11 12\n", "c"), InputError);
  EXPECT_THROW(parse_kitti_calibration("P2: 1 2 3 4 5 6 7 8 9 10 11 12\n", "c"), InputError);  // no P3
  EXPECT_THROW(parse_kitti_calibration("P2: 1 2 3\nP3: 1 2 3 4 5 6 7 8 9 10 11 12\n", "c"), InputError);
  // A non-numeric P2 line is skipped like the date line, so P2 is then missing.
  EXPECT_THROW(parse_kitti_calibration("P2: 1 2 x 4 5 6 7 8 9 10 11 12\nP3: 1 2 3 4 5 6 7 8 9 10 11 12\n", "c"),
               InputError);
  try {
    parse_kitti_calibration("P2: 1 2 3 4 5 6 7 8 9 10 11 12\n", "seq00/calib.txt");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("seq00/calib.txt"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("P3"), std::string::npos);
  }
}

TEST(KittiCalibration, AFolderIsRefusedAsSuch) {
  const auto dir = std::filesystem::temp_directory_path();
  try {
    read_kitti_calibration(dir.string());
    ADD_FAILURE() << "a folder accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder; expected its calib.txt file"), std::string::npos) << e.what();
  }
}

TEST(KittiCalibration, NonFiniteValuesAndAZeroP3FocalLengthAreErrors) {
  const std::string p3 = "P3: 7 0 6 -3 0 7 1 0 0 0 1 0\n";
  for (const char* bad : {"nan", "inf", "-inf"}) {
    const std::string p2 = std::string("P2: 7 0 6 ") + bad + " 0 7 1 0 0 0 1 0\n";
    try {
      parse_kitti_calibration(p2 + p3, "seq/calib.txt");
      ADD_FAILURE() << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("seq/calib.txt: KITTI calibration 'P2' value 4 of 12 is not finite"),
                std::string::npos) << e.what();
    }
  }
  try {
    parse_kitti_calibration("P2: 7 0 6 1 0 7 1 0 0 0 1 0\nP3: 0 0 6 -3 0 7 1 0 0 0 1 0\n", "c");
    ADD_FAILURE() << "P3 focal length 0 accepted (the baseline would divide by it)";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("P3 has a non-positive focal length"), std::string::npos) << e.what();
  }
}

TEST(IntrinsicsLayer, SpecWorkedExample) {
  // TartanAir preset, 640x480 raw: intrinsic[0,i,j] = (4j - 318)/320, [1,i,j] = (4i - 222)/320.
  const FrameGeometry g = plan_geometry({640, 480}, {}, false);
  const cv::Mat layer = network_intrinsics_layer(dataset_intrinsics("tartanair"), g);
  ASSERT_EQ(layer.size(), cv::Size(160, 112));
  ASSERT_EQ(layer.type(), CV_32FC2);
  EXPECT_NEAR(layer.at<cv::Vec2f>(0, 0)[0], -0.99375, 1e-6);
  EXPECT_NEAR(layer.at<cv::Vec2f>(0, 0)[1], -0.69375, 1e-6);
  EXPECT_NEAR(layer.at<cv::Vec2f>(111, 159)[0], 0.99375, 1e-6);
  EXPECT_NEAR(layer.at<cv::Vec2f>(111, 159)[1], 0.69375, 1e-6);
  for (int i = 0; i < 112; ++i)
    for (int j = 0; j < 160; ++j) {
      ASSERT_NEAR(layer.at<cv::Vec2f>(i, j)[0], (4.0 * j - 318) / 320, 1e-6);
      ASSERT_NEAR(layer.at<cv::Vec2f>(i, j)[1], (4.0 * i - 222) / 320, 1e-6);
    }
}

TEST(IntrinsicsLayer, RawLayerMatchesReferenceExactly) {
  const auto file = weights::SafetensorsFile::open(test::fixture_path("geometry.safetensors"));
  const Intrinsics tartan = dataset_intrinsics("tartanair"), kitti = dataset_intrinsics("kitti");
  const auto a = test::compare(make_intrinsics_layer(640, 480, tartan), test::tensor_mat(file, "tartanair.layer_raw"));
  EXPECT_EQ(a.count, 0u) << a.max;
  const auto b = test::compare(make_intrinsics_layer(1226, 370, kitti), test::tensor_mat(file, "kitti04.layer_raw"));
  EXPECT_EQ(b.count, 0u) << b.max;
}

TEST(IntrinsicsLayer, NetworkLayerMatchesReferenceForEveryGeometry) {
  const auto file = weights::SafetensorsFile::open(test::fixture_path("geometry.safetensors"));
  const auto fixture = test::read_json("geometry.json");  // outlives the loop over its cases
  for (const auto& c : fixture["cases"]) {
    const std::string name = c["name"];
    const FrameGeometry g = plan_geometry({c["raw"][0], c["raw"][1]}, {c["size"][0], c["size"][1]}, c["kitti"]);
    const cv::Mat layer = network_intrinsics_layer(dataset_intrinsics(std::string(c["preset"])), g);
    const cv::Mat expected = test::tensor_mat(file, name + ".intrinsic", true);  // [2, h, w]
    std::vector<float> chw(layer.total() * 2);
    hwc_to_chw(layer, chw.data());
    const cv::Mat got(expected.rows, expected.cols, CV_32F, chw.data());
    // OpenCV's float resize and the NumPy model may round differently by an ulp or so.
    const auto d = test::compare(got, expected, 2e-7);
    EXPECT_EQ(d.count, 0u) << name << " max diff " << d.max;
    const auto exact = test::compare(got, expected, 0);
    if (exact.count) std::cout << name << ": " << exact.count << " elements differ by <= " << exact.max << "\n";
  }
}

}  // namespace
}  // namespace dytanvo
