// --size, crop/resize geometry, network input planes, the frame list and its error paths.
#include <fstream>
#include <functional>
#include <iterator>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "dytanvo/input/camera.h"
#include "dytanvo/input/frames.h"
#include "dytanvo/input/network_inputs.h"
#include "dytanvo/input/input_error.h"
#include "input_fixtures.h"

namespace dytanvo {
namespace {

namespace fs = std::filesystem;

TEST(SizeOption, AcceptsEveryValidSize) {
  for (int h : valid_network_heights())
    for (int w : valid_network_widths()) {
      const NetworkSize s = parse_size_option(std::to_string(h) + "x" + std::to_string(w));
      EXPECT_EQ(s.height, h);
      EXPECT_EQ(s.width, w);
    }
  EXPECT_EQ(NetworkSize{}.height, 448);
  EXPECT_EQ(NetworkSize{}.width, 640);
}

TEST(SizeOption, RejectsOtherText) {
  for (const char* bad : {"", "448", "448x", "x640", "640x448", "448x641", "447x640", "448X640", "448x640x",
                          "-448x640", " 448x640", "448 x 640", "0448x640", "448x0640", "256x640", "448x1024"}) {
    EXPECT_THROW(parse_size_option(bad), InputError) << bad;
  }
  try {
    parse_size_option("100x100");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("320|384|448|512"), std::string::npos) << e.what();
  }
}

TEST(Geometry, PlansMatchTheReferenceAndTheSpecTable) {
  const auto fixture = test::read_json("geometry.json");  // outlives the loop over its cases
  for (const auto& c : fixture["cases"]) {
    const std::string name = c["name"];
    const FrameGeometry g = plan_geometry({c["raw"][0], c["raw"][1]}, {c["size"][0], c["size"][1]}, c["kitti"]);
    const cv::Size kr(c["kitti_resize"][0], c["kitti_resize"][1]), cr(c["crop_resize"][0], c["crop_resize"][1]);
    EXPECT_EQ(g.kitti_resize.value_or(cv::Size()), kr) << name;
    EXPECT_EQ(g.crop_resize.value_or(cv::Size()), cr) << name;
    EXPECT_EQ(g.crop.x, c["crop"][0]) << name;
    EXPECT_EQ(g.crop.y, c["crop"][1]) << name;
    EXPECT_EQ(g.network(), cv::Size(c["size"][1], c["size"][0])) << name;
  }
  // pipeline.md 4.5 rows, directly.
  EXPECT_EQ(plan_geometry({640, 480}, {}, false).crop, cv::Rect(0, 16, 640, 448));
  EXPECT_EQ(plan_geometry({960, 540}, {}, false).crop, cv::Rect(160, 46, 640, 448));
  EXPECT_EQ(plan_geometry({1164, 874}, {}, false).crop, cv::Rect(262, 213, 640, 448));
  EXPECT_EQ(plan_geometry({1241, 376}, {}, true).crop, cv::Rect(293, 0, 640, 448));
  EXPECT_EQ(*plan_geometry({640, 360}, {}, false).crop_resize, cv::Size(640, 448));
  EXPECT_FALSE(plan_geometry({640, 448}, {}, false).crop_resize.has_value());
  EXPECT_FALSE(plan_geometry({1226, 448}, {}, true).kitti_resize.has_value());
}

TEST(Geometry, CroppedFramesMatchTheReferenceBitExactly) {
  // Includes the uint8 bilinear resizes (KITTI, AirDOS, small/tall frames), where the model
  // emulates OpenCV's SIMD/scalar split of the vertical pass.
  const auto file = weights::SafetensorsFile::open(test::fixture_path("geometry.safetensors"));
  const auto fixture = test::read_json("geometry.json");  // outlives the loop over its cases
  for (const auto& c : fixture["cases"]) {
    const std::string name = c["name"];
    const cv::Mat raw = test::tensor_mat(file, name + ".raw1");
    const FrameGeometry g = plan_geometry(raw.size(), {c["size"][0], c["size"][1]}, c["kitti"]);
    const auto d = test::compare(apply_geometry(raw, g), test::tensor_mat(file, name + ".cropped1"));
    EXPECT_EQ(d.count, 0u) << name << " max diff " << d.max;
  }
}

TEST(Geometry, RejectsDataOfAnotherSize) {
  const FrameGeometry g = plan_geometry({640, 480}, {}, false);
  EXPECT_THROW(apply_geometry(cv::Mat(100, 100, CV_8UC3), g), InputError);
}

TEST(NetworkInput, PairMatchesTheReferenceDataLoader) {
  const auto file = weights::SafetensorsFile::open(test::fixture_path("geometry.safetensors"));
  for (const std::string name : {"tartanair", "kitti04"}) {
    FramePair pair;
    pair.first.bgr = test::tensor_mat(file, name + ".raw1");
    pair.second.bgr = test::tensor_mat(file, name + ".raw2");
    const bool kitti = name == "kitti04";
    const NetworkInputs in = prepare_pair(pair, dataset_intrinsics(kitti ? "kitti" : "tartanair"), {}, kitti);
    const cv::Mat e1 = test::tensor_mat(file, name + ".img1", true), e2 = test::tensor_mat(file, name + ".img2", true);
    ASSERT_EQ(in.img1.size(), e1.total());
    const auto d1 = test::compare(cv::Mat(e1.size(), CV_32F, const_cast<float*>(in.img1.data())), e1);
    const auto d2 = test::compare(cv::Mat(e2.size(), CV_32F, const_cast<float*>(in.img2.data())), e2);
    EXPECT_EQ(d1.count, 0u) << name << " " << d1.max;
    EXPECT_EQ(d2.count, 0u) << name << " " << d2.max;
    const cv::Mat ei = test::tensor_mat(file, name + ".intrinsic", true);
    const auto di = test::compare(cv::Mat(ei.size(), CV_32F, const_cast<float*>(in.intrinsic.data())), ei, 2e-7);
    EXPECT_EQ(di.count, 0u) << name << " " << di.max;
  }
}

TEST(NetworkInput, PlanesAreBgrOver255) {
  cv::Mat img(2, 3, CV_8UC3);
  for (int i = 0; i < 18; ++i) img.data[i] = uint8_t(i * 15);
  std::vector<float> planes(18);
  bgr_to_network_planes(img, planes.data());
  for (int ch = 0; ch < 3; ++ch)
    for (int p = 0; p < 6; ++p) EXPECT_EQ(planes[ch * 6 + p], float(img.data[p * 3 + ch]) / 255.0f);
  EXPECT_EQ(255.0f / 255.0f, 1.0f);
}

// ---------------------------------------------------------------- frame list

void touch(const fs::path& p) { std::ofstream(p) << "x"; }

cv::Mat test_frame(int w, int h, int seed) {
  cv::Mat img(h, w, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
  img.at<cv::Vec3b>(0, 0) = {uint8_t(seed), 0, 0};
  return img;
}

TEST(FrameList, FiltersAndSortsLikeTheReference) {
  const auto dir = test::scratch_dir("names");
  const auto fx = test::read_json("names.json");
  for (const std::string name : fx["names"]) touch(dir / fs::u8path(name));
  fs::create_directory(dir / "folder.png");  // not a file: skipped
  std::vector<std::string> expected;
  for (std::string s : fx["sorted"]) expected.push_back(dir.string() + s.substr(3));
  EXPECT_EQ(list_frame_files(dir.string()), expected);
  EXPECT_TRUE(is_frame_file_name("a.jpeg"));
  EXPECT_FALSE(is_frame_file_name("a.PNG"));
  EXPECT_FALSE(is_frame_file_name("a.png.bak"));
}

TEST(FrameList, MissingFolderOrNoFramesAreErrors) {
  const auto dir = test::scratch_dir("empty");
  EXPECT_THROW(list_frame_files((dir / "missing").string()), InputError);
  EXPECT_THROW(FrameSource::open((dir / "missing").string()), InputError);
  touch(dir / "readme.txt");
  touch(dir / "x.PNG");
  try {
    list_frame_files(dir.string());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.string()), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("'x.PNG' is not read"), std::string::npos) << e.what();
  }
  touch(dir / "plain_file");
  EXPECT_THROW(list_frame_files((dir / "plain_file").string()), InputError);
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(FrameLoading, ReadsColourFramesAsBgr) {
  const auto dir = test::scratch_dir("load");
  const cv::Mat img = test_frame(37, 21, 1);
  cv::imwrite((dir / "a.png").string(), img);
  EXPECT_EQ(test::compare(load_frame((dir / "a.png").string()), img).count, 0u);
  cv::Mat rgba;
  cv::cvtColor(img, rgba, cv::COLOR_BGR2BGRA);
  cv::imwrite((dir / "b.png").string(), rgba);  // alpha is dropped as imread does by default
  EXPECT_EQ(test::compare(load_frame((dir / "b.png").string()), img).count, 0u);
  cv::imwrite((dir / "c.jpg").string(), img);
  EXPECT_EQ(load_frame((dir / "c.jpg").string()).type(), CV_8UC3);
}

TEST(FrameLoading, RejectsUnreadableAndDeepFiles) {
  const auto dir = test::scratch_dir("bad");
  std::ofstream(dir / "garbage.png") << "not an image at all";
  cv::Mat deep(8, 8, CV_16UC3, cv::Scalar::all(1000));
  cv::imwrite((dir / "deep.png").string(), deep);
  for (const char* name : {"garbage.png", "deep.png", "missing.png"}) {
    const std::string path = (dir / name).string();
    const std::string msg = error_of([&] { load_frame(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << name << ": '" << msg << "'";
  }
  EXPECT_NE(error_of([&] { load_frame((dir / "deep.png").string()); }).find("8 bits"), std::string::npos);
}

// cv2.imread's default: a grayscale frame becomes 3-channel BGR with equal channels.
TEST(FrameLoading, GrayscaleFramesBecomeBgrAsTheReferenceReadsThem) {
  const auto dir = test::scratch_dir("gray");
  cv::Mat gray(8, 8, CV_8U);
  cv::randu(gray, 0, 255);
  cv::imwrite((dir / "gray.png").string(), gray);
  cv::imwrite((dir / "gray.jpg").string(), gray);
  for (const char* name : {"gray.png", "gray.jpg"}) {
    const cv::Mat img = load_frame((dir / name).string());
    ASSERT_EQ(img.type(), CV_8UC3) << name;
    std::vector<cv::Mat> ch;
    cv::split(img, ch);
    EXPECT_EQ(cv::countNonZero(ch[0] != ch[1]) + cv::countNonZero(ch[1] != ch[2]), 0) << name;
  }
  EXPECT_EQ(cv::countNonZero(load_frame((dir / "gray.png").string()).reshape(1, 64).col(0) != gray.reshape(1, 64)), 0);
}

TEST(FramePairs, PairsConsecutiveFramesOfAFolder) {
  const auto dir = test::scratch_dir("pairs");
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 4; ++i) {
    frames.push_back(test_frame(24, 16, i));
    cv::imwrite((dir / ("f" + std::to_string(i) + ".png")).string(), frames.back());
  }
  FrameSource source = FrameSource::open(dir.string());
  EXPECT_EQ(source.frame_count(), 4u);
  FramePairs pairs(std::move(source));
  FramePair p;
  int count = 0;
  while (pairs.next(p)) {
    EXPECT_EQ(p.index, size_t(count));
    EXPECT_EQ(test::compare(p.first.bgr, frames[count]).count, 0u);
    EXPECT_EQ(test::compare(p.second.bgr, frames[count + 1]).count, 0u);
    EXPECT_NE(p.second.name.find("f" + std::to_string(count + 1) + ".png"), std::string::npos);
    ++count;
  }
  EXPECT_EQ(count, 3);
}

TEST(FramePairs, SizeMismatchAndSingleFrameAreErrors) {
  const auto dir = test::scratch_dir("mismatch");
  cv::imwrite((dir / "0.png").string(), test_frame(24, 16, 0));
  cv::imwrite((dir / "1.png").string(), test_frame(24, 16, 1));
  cv::imwrite((dir / "2.png").string(), test_frame(25, 16, 2));
  FramePairs pairs(FrameSource::open(dir.string()));
  FramePair p;
  EXPECT_TRUE(pairs.next(p));
  const std::string msg = error_of([&] { pairs.next(p); });
  EXPECT_NE(msg.find((dir / "2.png").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("same size"), std::string::npos) << msg;

  const auto single = test::scratch_dir("single");
  cv::imwrite((single / "0.png").string(), test_frame(24, 16, 0));
  FramePairs one(FrameSource::open(single.string()));
  EXPECT_THROW(one.next(p), InputError);
}

TEST(FramePairs, ReadsAVideo) {
  const auto dir = test::scratch_dir("video");
  const std::string path = (dir / "clip.avi").string();
  cv::VideoWriter writer(path, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, {64, 48});
  if (!writer.isOpened()) GTEST_SKIP() << "no MJPEG writer in this OpenCV build";
  for (int i = 0; i < 5; ++i) writer.write(test_frame(64, 48, i));
  writer.release();
  FrameSource source = FrameSource::open(path);
  EXPECT_FALSE(source.frame_count().has_value());
  FramePairs pairs(std::move(source));
  FramePair p;
  int count = 0;
  while (pairs.next(p)) {
    EXPECT_EQ(p.first.bgr.size(), cv::Size(64, 48));
    EXPECT_EQ(p.second.bgr.type(), CV_8UC3);
    ++count;
  }
  EXPECT_EQ(count, 4);
}

TEST(FrameSource, FrameRateOfAVideoOnly) {
  const auto dir = test::scratch_dir("video_fps");
  const std::string path = (dir / "clip.avi").string();
  // FFmpeg's writer keeps a fractional rate (OpenCV's own MJPEG writer rounds it to 8).
  cv::VideoWriter writer(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 7.5, {64, 48});
  if (!writer.isOpened()) GTEST_SKIP() << "no FFmpeg MJPEG writer in this OpenCV build";
  for (int i = 0; i < 3; ++i) writer.write(test_frame(64, 48, i));
  writer.release();
  EXPECT_EQ(FrameSource::open(path).frames_per_second(), 7.5);
  cv::imwrite((dir / "0.png").string(), test_frame(24, 16, 0));
  EXPECT_FALSE(FrameSource::open(dir.string()).frames_per_second().has_value());
}

TEST(FramePairs, UnopenableVideoIsAnError) {
  const auto dir = test::scratch_dir("badvideo");
  std::ofstream(dir / "clip.mp4") << "garbage";
  EXPECT_THROW(
      {
        FramePairs pairs(FrameSource::open((dir / "clip.mp4").string()));
        FramePair p;
        pairs.next(p);
      },
      InputError);
}

// A damaged file is one InputError naming it, with the decoder's reason; nothing of libpng,
// FFmpeg or OpenCV reaches the terminal.
std::string quiet_error_of(const std::function<void()>& f, std::string& printed) {
  testing::internal::CaptureStderr();
  const std::string msg = error_of(f);
  printed = testing::internal::GetCapturedStderr();
  return msg;
}

std::vector<uint8_t> png_bytes(const cv::Mat& img) {
  std::vector<uint8_t> bytes;
  cv::imencode(".png", img, bytes);
  return bytes;
}

void write_bytes(const fs::path& path, const std::vector<uint8_t>& bytes, size_t count) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(count));
}

TEST(FrameLoading, ACutPngIsOneClearErrorWithoutLibraryNoise) {
  const auto dir = test::scratch_dir("cut_png");
  const auto bytes = png_bytes(test_frame(64, 48, 3));
  write_bytes(dir / "cut.png", bytes, bytes.size() / 2);
  std::string printed;
  const std::string msg = quiet_error_of([&] { load_frame((dir / "cut.png").string()); }, printed);
  EXPECT_NE(msg.find("cannot read frame '" + (dir / "cut.png").string() + "'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("libpng error"), std::string::npos) << "the decoder's reason is kept in the message: " << msg;
  EXPECT_EQ(printed, "") << "nothing printed beside the error";
}

TEST(FrameLoading, AHeaderClaimingAHugeImageIsRefusedBeforeDecoding) {
  const auto dir = test::scratch_dir("huge_png");
  auto bytes = png_bytes(test_frame(64, 48, 4));
  // IHDR width and height (bytes 16-23) set to 100000 x 100000; the chunk CRC no longer matters
  // since the header check comes first.
  for (int at : {16, 20}) {
    const uint32_t v = 100000;
    for (int i = 0; i < 4; ++i) bytes[at + i] = uint8_t(v >> (24 - 8 * i));
  }
  write_bytes(dir / "huge.png", bytes, bytes.size());
  std::string printed;
  const std::string msg = quiet_error_of([&] { load_frame((dir / "huge.png").string()); }, printed);
  EXPECT_NE(msg.find("its header claims 100000x100000 pixels, more than the 2^30"), std::string::npos) << msg;
  EXPECT_EQ(printed, "");
}

TEST(FramePairs, ACutVideoEndsWithAnErrorNamingTheFrameCounts) {
  const auto dir = test::scratch_dir("cut_video");
  const std::string path = (dir / "clip.avi").string();
  cv::VideoWriter writer(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, {64, 48});
  if (!writer.isOpened()) GTEST_SKIP() << "no FFmpeg MJPEG writer in this OpenCV build";
  for (int i = 0; i < 20; ++i) writer.write(test_frame(64, 48, i));
  writer.release();
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes{std::istreambuf_iterator<char>(in), {}};
  const std::string cut = (dir / "cut.avi").string();
  write_bytes(cut, bytes, bytes.size() / 2);
  FrameSource source = FrameSource::open(cut);
  Frame frame;
  int read = 0;
  std::string printed;
  const std::string msg = quiet_error_of([&] { while (source.next(frame)) ++read; }, printed);
  EXPECT_GT(read, 2);
  EXPECT_LT(read, 19);
  EXPECT_NE(msg.find("video '" + cut + "' ended after " + std::to_string(read) + " of the 20 frames"), std::string::npos)
      << msg;
  EXPECT_EQ(printed, "");
  // The whole file reads to its end without complaint.
  FrameSource whole = FrameSource::open(path);
  read = 0;
  while (whole.next(frame)) ++read;
  EXPECT_EQ(read, 20);
}

TEST(FramePairs, ATextFileGivenAsAVideoIsOneClearError) {
  const auto dir = test::scratch_dir("text_video");
  std::ofstream(dir / "notes.mp4") << "these are my notes, not a video\n";
  std::string printed;
  const std::string msg = quiet_error_of([&] { FrameSource::open((dir / "notes.mp4").string()); }, printed);
  EXPECT_NE(msg.find("cannot open video '" + (dir / "notes.mp4").string() + "' (moov atom not found)"),
            std::string::npos) << "FFmpeg's reason, without its [component @ address] prefix: " << msg;
  EXPECT_EQ(printed, "") << "no FFmpeg or GStreamer noise";
}

}  // namespace
}  // namespace dytanvo
