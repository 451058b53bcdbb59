// Pose/motion/ground-truth readers and writers: formats, round trips and error messages.
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dytanvo/eval/trajectory_io.h"
#include "eval_test_util.h"

namespace dytanvo {
namespace {

using ::testing::HasSubstr;
using testing::closeRel;
using testing::expected;
using testing::fixture;
using testing::scratchDir;
using testing::writeText;

// Runs `read` and returns the TrajectoryFileError it must throw.
template <typename Read>
TrajectoryFileError expectFileError(Read read) {
  try {
    read();
  } catch (const TrajectoryFileError& e) {
    return e;
  }
  ADD_FAILURE() << "no TrajectoryFileError thrown";
  return TrajectoryFileError("", 0, "");
}

std::string readAll(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(GtFormat, ParsesTheFourNames) {
  EXPECT_EQ(parse_gt_format("tartanair"), GtFormat::TartanAir);
  EXPECT_EQ(parse_gt_format("kitti"), GtFormat::Kitti);
  EXPECT_EQ(parse_gt_format("airdos"), GtFormat::AirDos);
  EXPECT_EQ(parse_gt_format("tum"), GtFormat::Tum);
  EXPECT_EQ(gt_format_name(GtFormat::Tum), "tum");
  EXPECT_THROW(parse_gt_format("euroc"), std::invalid_argument);
}

TEST(Readers, TartanAirSkipsCommentsBlankLinesAndAcceptsPlusSigns) {
  const auto dir = scratchDir();
  writeText(dir / "gt.txt", "# header\n\n1 2 3 0 0 0 1  # trailing comment\n  +4\t5 6e0 0 0 1 0\r\n");
  const std::vector<PoseQuat> poses = read_tartan_air_poses(dir / "gt.txt");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].position, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(poses[1].position, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(poses[1].quat, Eigen::Vector4d(0, 0, 1, 0));
}

TEST(Readers, MissingFileNamesTheFile) {
  const auto e = expectFileError([] { read_tartan_air_poses("/nonexistent/pose_left.txt"); });
  EXPECT_THAT(e.what(), HasSubstr("/nonexistent/pose_left.txt"));
  EXPECT_THAT(e.what(), HasSubstr("cannot open"));
  EXPECT_EQ(e.line(), 0u);
}

TEST(Readers, WrongColumnCountNamesLineAndExpectation) {
  const auto dir = scratchDir();
  writeText(dir / "gt.txt", "0 0 0 0 0 0 1\n# comment\n1 2 3 4 5 6\n");
  const auto e = expectFileError([&] { read_tartan_air_poses(dir / "gt.txt"); });
  EXPECT_EQ(e.line(), 3u);
  EXPECT_THAT(e.what(), HasSubstr("gt.txt:3"));
  EXPECT_THAT(e.what(), HasSubstr("found 6 columns, expected 7"));
  EXPECT_THAT(e.what(), HasSubstr("tx ty tz qx qy qz qw"));
}

TEST(Readers, BadNumberNamesLineAndColumn) {
  const auto dir = scratchDir();
  writeText(dir / "motions.txt", "0 0 0 0 0 0\n0 0 0.1x 0 0 0\n");
  const auto e = expectFileError([&] { read_motions(dir / "motions.txt"); });
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.what(), HasSubstr("column 3 '0.1x' is not a number"));
}

TEST(Readers, KittiNeedsTwelveColumns) {
  const auto dir = scratchDir();
  writeText(dir / "00.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 0 1 0 0 0\n");
  const auto e = expectFileError([&] { read_kitti_poses(dir / "00.txt"); });
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.what(), HasSubstr("expected 12"));
  EXPECT_THAT(e.what(), HasSubstr("3x4"));
}

TEST(Readers, EmptyFileAndZeroQuaternionAreErrors) {
  const auto dir = scratchDir();
  writeText(dir / "empty.txt", "# nothing\n\n");
  EXPECT_THAT(expectFileError([&] { read_tartan_air_poses(dir / "empty.txt"); }).what(), HasSubstr("no data lines"));
  writeText(dir / "zero.txt", "0 0 0 0 0 0 1\n1 1 1 0 0 0 0\n");
  const auto e = expectFileError([&] { read_tartan_air_poses(dir / "zero.txt"); });
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.what(), HasSubstr("zero norm"));
}

TEST(Readers, AirDosDropsTheTimestampColumn) {
  const GroundTruth gt = read_ground_truth(fixture("airdos_gt.txt"), GtFormat::AirDos);
  ASSERT_EQ(gt.poses.size(), 40u);
  ASSERT_EQ(gt.timestamps.size(), 40u);
  EXPECT_DOUBLE_EQ(gt.timestamps[3], 0.30000000000000004);
  EXPECT_EQ(gt.poses[0].position, Eigen::Vector3d(6, 0, 0));
  // Seven columns are wrong for AirDOS.
  EXPECT_THROW(read_ground_truth(fixture("circle_gt.txt"), GtFormat::AirDos), TrajectoryFileError);
}

TEST(Readers, TumReadsTimestampsAndSkipsTheHeader) {
  const GroundTruth gt = read_ground_truth(fixture("figure8_gt.tum"), GtFormat::Tum);
  const auto& want = expected()["figure8"];
  ASSERT_EQ(gt.poses.size(), 150u);
  for (std::size_t i = 0; i < gt.timestamps.size(); ++i) EXPECT_EQ(gt.timestamps[i], want["timestamps"][i].get<double>());
}

TEST(Readers, KittiIsConvertedToNed) {
  const GroundTruth gt = read_ground_truth(fixture("kitti_gt.txt"), GtFormat::Kitti);
  testing::expectPosesClose(gt.poses, expected()["kitti"]["gt_ned_poses"], 1e-12);
  // The car drives along camera z, which is NED x.
  EXPECT_NEAR(gt.poses[1].position.x(), 3.0, 1e-12);
  EXPECT_TRUE(gt.timestamps.empty());
}

TEST(Writers, TartanAirUsesSavetxtFormatAndRoundTrips) {
  const auto dir = scratchDir();
  const std::vector<PoseQuat> poses = read_tartan_air_poses(fixture("circle_gt.txt"));
  write_tartan_air_poses(dir / "out.txt", poses);
  EXPECT_EQ(readAll(dir / "out.txt"), readAll(fixture("circle_gt.txt")));  // byte-identical to NumPy's savetxt
  const std::vector<PoseQuat> back = read_tartan_air_poses(dir / "out.txt");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(back[i].position, poses[i].position);
    EXPECT_EQ(back[i].quat, poses[i].quat);
  }
}

TEST(Writers, TumWithFrameIndicesOrGivenTimes) {
  const auto dir = scratchDir();
  std::vector<PoseQuat> poses(3);
  poses[1].position = {1, 2, 3};
  write_tum_poses(dir / "index.tum", poses);
  const GroundTruth by_index = read_ground_truth(dir / "index.tum", GtFormat::Tum);
  EXPECT_EQ(by_index.timestamps, (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(by_index.poses[1].position, Eigen::Vector3d(1, 2, 3));
  EXPECT_THAT(readAll(dir / "index.tum"), ::testing::StartsWith("0 0.000000000000000000e+00 "));

  write_tum_poses(dir / "times.tum", poses, {1305031102.175304, 1305031102.211214, 1305031102.243211});
  const GroundTruth timed = read_ground_truth(dir / "times.tum", GtFormat::Tum);
  EXPECT_EQ(timed.timestamps[1], 1305031102.211214);
  EXPECT_THAT(readAll(dir / "times.tum"), ::testing::StartsWith("1305031102.175304 "));
  EXPECT_THROW(write_tum_poses(dir / "bad.tum", poses, {1.0}), std::invalid_argument);
}

TEST(Writers, MotionsRoundTripExactly) {
  const auto dir = scratchDir();
  const std::vector<Motion> motions = read_motions(fixture("circle_est_motions.txt"));
  ASSERT_EQ(motions.size(), 59u);
  write_motions(dir / "motions.txt", motions);
  EXPECT_EQ(readAll(dir / "motions.txt"), readAll(fixture("circle_est_motions.txt")));
  EXPECT_EQ(read_motions(dir / "motions.txt"), motions);
}

TEST(Writers, KittiRoundTrip) {
  const auto dir = scratchDir();
  const std::vector<Eigen::Matrix4d> poses = read_kitti_poses(fixture("kitti_gt.txt"));
  write_kitti_poses(dir / "00.txt", poses);
  EXPECT_EQ(read_kitti_poses(dir / "00.txt"), poses);
}

TEST(Writers, KittiFileOfTheCameraFrameReadsBackAsTheNedTrajectory) {
  const auto dir = scratchDir();
  const std::vector<PoseQuat> ned = read_tartan_air_poses(fixture("circle_gt.txt"));
  write_kitti_poses(dir / "trajectory_kitti.txt", camera_frame_transforms(ned));
  const GroundTruth back = read_ground_truth(dir / "trajectory_kitti.txt", GtFormat::Kitti);
  ASSERT_EQ(back.poses.size(), ned.size());
  for (std::size_t i = 0; i < ned.size(); ++i)
    EXPECT_LT((pose_to_transform(back.poses[i]) - pose_to_transform(ned[i])).cwiseAbs().maxCoeff(), 1e-12) << i;
}

TEST(Timestamps, FirstColumnOnlySkippingCommentsAndBlankLines) {
  const auto dir = scratchDir();
  // TUM's rgb.txt: a header, then `timestamp filename`.
  writeText(dir / "rgb.txt", "# color images\n# timestamp filename\n\n1305031102.175304 rgb/1305031102.175304.png\n"
                             "  1305031102.211214\trgb/1305031102.211214.png  # late\r\n+1305031102.243211\n");
  EXPECT_EQ(read_timestamps(dir / "rgb.txt"), (std::vector<double>{1305031102.175304, 1305031102.211214, 1305031102.243211}));
}

TEST(Timestamps, DividedByTheUnitsPerSecond) {
  const auto dir = scratchDir();
  writeText(dir / "data.csv", "#timestamp [ns],filename\n1403636579758555392,1403636579758555392.png\n"
                              "1403636579808555520,1403636579808555520.png\n");
  const std::vector<double> ns = read_timestamps(dir / "data.csv", 1e9);
  ASSERT_EQ(ns.size(), 2u);
  EXPECT_EQ(ns[0], 1403636579758555392.0 / 1e9);
  EXPECT_NEAR(ns[1] - ns[0], 0.05, 1e-6);
  writeText(dir / "ms.txt", "0\n33\n66.5\n");
  EXPECT_EQ(read_timestamps(dir / "ms.txt", 1e3), (std::vector<double>{0, 0.033, 0.0665}));
}

TEST(Timestamps, NonNumberNamesTheLine) {
  const auto dir = scratchDir();
  writeText(dir / "times.txt", "0.0\n# comment\nrgb/1.png 0.1\n");
  const auto e = expectFileError([&] { read_timestamps(dir / "times.txt"); });
  EXPECT_EQ(e.line(), 3u);
  EXPECT_THAT(e.what(), HasSubstr("times.txt:3"));
  EXPECT_THAT(e.what(), HasSubstr("'rgb/1.png' is not a number"));
}

TEST(Timestamps, MustIncreaseStrictly) {
  const auto dir = scratchDir();
  writeText(dir / "same.txt", "0\n1\n1\n");
  const auto same = expectFileError([&] { read_timestamps(dir / "same.txt"); });
  EXPECT_EQ(same.line(), 3u);
  EXPECT_THAT(same.what(), HasSubstr("increase strictly"));
  writeText(dir / "back.txt", "5\n4\n");
  EXPECT_EQ(expectFileError([&] { read_timestamps(dir / "back.txt"); }).line(), 2u);
}

TEST(Timestamps, NanInfAndEmptyFilesAreErrors) {
  const auto dir = scratchDir();
  for (const char* bad : {"nan", "inf", "-inf"}) {
    writeText(dir / "t.txt", std::string("0\n") + bad + "\n");
    const auto e = expectFileError([&] { read_timestamps(dir / "t.txt"); });
    EXPECT_EQ(e.line(), 2u) << bad;
    EXPECT_THAT(e.what(), HasSubstr("is not finite")) << bad;
  }
  writeText(dir / "empty.txt", "# no frames\n\n");
  EXPECT_THAT(expectFileError([&] { read_timestamps(dir / "empty.txt"); }).what(), HasSubstr("no data lines"));
  EXPECT_THAT(expectFileError([] { read_timestamps("/nonexistent/times.txt"); }).what(), HasSubstr("cannot open"));
}

TEST(Writers, UnwritablePathIsAnError) {
  EXPECT_THROW(write_motions("/nonexistent/dir/motions.txt", {}), TrajectoryFileError);
}

TEST(ResultName, FollowsTheReference) {
  EXPECT_EQ(result_name("airdos", "", "data/AirDOS/image_0"), "airdos__image_0");
  EXPECT_EQ(result_name("kitti", "vonet_ft.pkl", "/data/kitti/00/image_2"), "kitti_vonet_ft_image_2");
  EXPECT_EQ(result_name("tartanair", "a.b.c", "frames/"), "tartanair_a_");
}

}  // namespace
}  // namespace dytanvo
