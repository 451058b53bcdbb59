// Trajectory, motion and ground-truth text files (spec/pipeline.md §11.1, §13).
// Readers follow numpy.loadtxt: whitespace-separated numbers, '#' starts a comment, blank lines
// are skipped, and every data line must have the same number of columns. Writers use NumPy's
// savetxt default "%.18e", so pose files are byte-identical with the reference's.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "dytanvo/eval/geometry.h"

namespace dytanvo {

// Every reader error names the file and, where there is one, the 1-based line number.
class TrajectoryFileError : public std::runtime_error {
 public:
  TrajectoryFileError(const std::filesystem::path& file, std::size_t line, const std::string& what);
  const std::filesystem::path& file() const { return file_; }
  std::size_t line() const { return line_; }  // 0 when the problem is not on one line

 private:
  std::filesystem::path file_;
  std::size_t line_;
};

// Numeric rows of a text file together with the line each came from.
struct NumericTable {
  std::vector<std::vector<double>> rows;
  std::vector<std::size_t> line_numbers;
};
// Throws TrajectoryFileError for a missing file, a non-number, a wrong column count
// (`expected_columns`, or the first row's count when empty) or a file without data rows.
NumericTable read_numeric_table(const std::filesystem::path& file, std::optional<std::size_t> expected_columns,
                              std::string_view expected_what);

// tartanair: `tx ty tz qx qy qz qw` (NED body convention, used as is).
// airdos:    `timestamp tx ty tz qx qy qz qw` (timestamp kept, pose as tartanair).
// kitti:     12 values per line, a row-major 3x4 camera-to-world matrix in the camera frame
//            (x right, y down, z forward); converted to NED with kitti2tartan (§11.1), since
//            the estimate is in NED and relative metrics compare frames directly.
// tum:       `t tx ty tz qx qy qz qw` (evo's TUM format), used as is.
enum class GtFormat { TartanAir, Kitti, AirDos, Tum };
// Accepts "tartanair", "kitti", "airdos", "tum"; throws std::invalid_argument otherwise.
GtFormat parse_gt_format(std::string_view name);
std::string_view gt_format_name(GtFormat format);

struct GroundTruth {
  std::vector<PoseQuat> poses;    // TartanAir convention: camera-to-world, NED body axes
  std::vector<double> timestamps;  // from airdos/tum files; empty for the other formats
};
GroundTruth read_ground_truth(const std::filesystem::path& file, GtFormat format);

std::vector<PoseQuat> read_tartan_air_poses(const std::filesystem::path& file);
std::vector<Eigen::Matrix4d> read_kitti_poses(const std::filesystem::path& file);  // as stored, no frame change
std::vector<Motion> read_motions(const std::filesystem::path& file);              // `tx ty tz rx ry rz`
// One timestamp per data line, its first column up to a blank or a comma (KITTI times.txt, TUM
// rgb.txt, EuRoC's data.csv; the columns after it, such as file names, are ignored), divided by
// `units_per_second` (1e9 for EuRoC's nanoseconds). Every time must be finite and later than the
// one before.
std::vector<double> read_timestamps(const std::filesystem::path& file, double units_per_second = 1);

// `tx ty tz qx qy qz qw` per line.
void write_tartan_air_poses(const std::filesystem::path& file, const std::vector<PoseQuat>& poses);
// `t tx ty tz qx qy qz qw` per line; t = frame index when `timestamps` is empty.
void write_tum_poses(const std::filesystem::path& file, const std::vector<PoseQuat>& poses,
                   const std::vector<double>& timestamps = {});
// 12 values per line (row-major 3x4), KITTI odometry style.
void write_kitti_poses(const std::filesystem::path& file, const std::vector<Eigen::Matrix4d>& poses);
// `tx ty tz rx ry rz` per line.
void write_motions(const std::filesystem::path& file, const std::vector<Motion>& motions);

// §13 `<name>` = `<dataset>_<vo model name up to its first '.'>_<last '/'-component of test dir>`.
std::string result_name(std::string_view dataset, std::string_view vo_model_name, std::string_view test_dir);

}  // namespace dytanvo
