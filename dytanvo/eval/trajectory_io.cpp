#include "dytanvo/eval/trajectory_io.h"

#include <cerrno>
#include <cstring>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace dytanvo {
namespace {

// "file:line: what" (a stream: GCC 12 warns falsely about chained std::string concatenation).
std::string describe(const std::filesystem::path& file, std::size_t line, const std::string& what) {
  std::ostringstream message;
  message << file.string();
  if (line > 0) message << ':' << line;
  message << ": " << what;
  return message.str();
}

// One whitespace-separated number; a leading '+' is accepted like Python's float().
std::optional<double> parse_number(std::string_view token) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  double value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return value;
}

std::vector<std::string_view> split_whitespace(std::string_view text) {
  std::vector<std::string_view> tokens;
  const char* blanks = " \t\r\f\v";
  std::size_t pos = text.find_first_not_of(blanks);
  while (pos != std::string_view::npos) {
    const std::size_t end = text.find_first_of(blanks, pos);
    tokens.push_back(text.substr(pos, end == std::string_view::npos ? end : end - pos));
    pos = end == std::string_view::npos ? end : text.find_first_not_of(blanks, end);
  }
  return tokens;
}

std::string_view strip_comment(std::string_view line) { return line.substr(0, line.find('#')); }

// Calls `on_line(tokens, line_number)` for every data line of `file` (numpy.loadtxt's conventions:
// '#' comments and blank lines skipped); a missing file or one without data lines is an error.
template <typename OnLine>
void for_each_data_line(const std::filesystem::path& file, std::string_view expected_what, OnLine on_line) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw TrajectoryFileError(file, 0, "is a folder; expected a text file of " + std::string(expected_what));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw TrajectoryFileError(file, 0, "cannot open file (expected " + std::string(expected_what) + ")");
  std::string line;
  bool any = false;
  for (std::size_t line_number = 1; std::getline(in, line); ++line_number) {
    const std::vector<std::string_view> tokens = split_whitespace(strip_comment(line));
    if (tokens.empty()) continue;
    on_line(tokens, line_number);
    any = true;
  }
  if (!any) throw TrajectoryFileError(file, 0, "no data lines (expected " + std::string(expected_what) + ")");
}

std::ofstream open_for_writing(const std::filesystem::path& file) {
  std::ofstream out(file, std::ios::binary);
  if (!out) throw TrajectoryFileError(file, 0, "cannot open for writing");
  return out;
}

// NumPy savetxt's default format; Python formats the float64 value of every entry.
void append_scientific(std::string& line, double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.18e", value);
  if (!line.empty()) line += ' ';
  line += buffer;
}

// Shortest text that reads back to the same double (timestamps stay readable: "0", "12.5").
void append_shortest(std::string& line, double value) {
  char buffer[40];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  if (!line.empty()) line += ' ';
  line.append(buffer, result.ptr);
}

void write_lines(const std::filesystem::path& file, const std::vector<std::string>& lines) {
  std::ofstream out = open_for_writing(file);
  for (const std::string& line : lines) out << line << '\n';
  out.flush();  // a full disk shows here, not silently in the destructor
  if (!out) throw TrajectoryFileError(file, 0, std::string("write failed: ") + std::strerror(errno));
}

std::string pose_line(const PoseQuat& pose) {
  std::string line;
  for (int i = 0; i < 3; ++i) append_scientific(line, pose.position[i]);
  for (int i = 0; i < 4; ++i) append_scientific(line, pose.quat[i]);
  return line;
}

PoseQuat pose_from_columns(const std::vector<double>& row, std::size_t first) {
  PoseQuat pose;
  pose.position = Eigen::Vector3d(row[first], row[first + 1], row[first + 2]);
  pose.quat = Eigen::Vector4d(row[first + 3], row[first + 4], row[first + 5], row[first + 6]);
  return pose;
}

Eigen::Matrix4d matrix_from_row(const std::vector<double>& row) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = row[4 * r + c];
  return T;
}

// Quaternions of zero norm cannot be normalised later; report them where they are.
void check_quaternions(const std::filesystem::path& file, const NumericTable& table, std::size_t first_quat_column) {
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    double norm2 = 0;
    for (std::size_t c = first_quat_column; c < first_quat_column + 4; ++c) norm2 += table.rows[r][c] * table.rows[r][c];
    if (!(norm2 > 0)) throw TrajectoryFileError(file, table.line_numbers[r], "quaternion (qx qy qz qw) has zero norm");
  }
}

// Timestamped formats (airdos, tum): column 0 is the time, columns 1..7 the pose.
GroundTruth read_timestamped_poses(const std::filesystem::path& file, std::string_view what) {
  const NumericTable table = read_numeric_table(file, 8, what);
  check_quaternions(file, table, 4);
  GroundTruth gt;
  for (const std::vector<double>& row : table.rows) {
    gt.timestamps.push_back(row[0]);
    gt.poses.push_back(pose_from_columns(row, 1));
  }
  return gt;
}

}  // namespace

TrajectoryFileError::TrajectoryFileError(const std::filesystem::path& file, std::size_t line, const std::string& what)
    : std::runtime_error(describe(file, line, what)), file_(file), line_(line) {}

NumericTable read_numeric_table(const std::filesystem::path& file, std::optional<std::size_t> expected_columns,
                              std::string_view expected_what) {
  NumericTable table;
  for_each_data_line(file, expected_what, [&](const std::vector<std::string_view>& tokens, std::size_t line_number) {
    if (!expected_columns) expected_columns = tokens.size();
    if (tokens.size() != *expected_columns)
      throw TrajectoryFileError(file, line_number,
                                "found " + std::to_string(tokens.size()) + " columns, expected " +
                                    std::to_string(*expected_columns) + " (" + std::string(expected_what) + ")");
    std::vector<double> row;
    for (std::size_t c = 0; c < tokens.size(); ++c) {
      const std::optional<double> value = parse_number(tokens[c]);
      if (!value)
        throw TrajectoryFileError(file, line_number,
                                  "column " + std::to_string(c + 1) + " '" + std::string(tokens[c]) +
                                      "' is not a number (expected " + std::string(expected_what) + ")");
      row.push_back(*value);
    }
    table.rows.push_back(std::move(row));
    table.line_numbers.push_back(line_number);
  });
  return table;
}

GtFormat parse_gt_format(std::string_view name) {
  if (name == "tartanair") return GtFormat::TartanAir;
  if (name == "kitti") return GtFormat::Kitti;
  if (name == "airdos") return GtFormat::AirDos;
  if (name == "tum") return GtFormat::Tum;
  throw std::invalid_argument("unknown ground-truth format '" + std::string(name) +
                              "' (expected tartanair, kitti, airdos or tum)");
}

std::string_view gt_format_name(GtFormat format) {
  switch (format) {
    case GtFormat::TartanAir: return "tartanair";
    case GtFormat::Kitti: return "kitti";
    case GtFormat::AirDos: return "airdos";
    case GtFormat::Tum: return "tum";
  }
  return "?";
}

std::vector<PoseQuat> read_tartan_air_poses(const std::filesystem::path& file) {
  const NumericTable table = read_numeric_table(file, 7, "tx ty tz qx qy qz qw");
  check_quaternions(file, table, 3);
  std::vector<PoseQuat> poses;
  for (const std::vector<double>& row : table.rows) poses.push_back(pose_from_columns(row, 0));
  return poses;
}

std::vector<Eigen::Matrix4d> read_kitti_poses(const std::filesystem::path& file) {
  const NumericTable table = read_numeric_table(file, 12, "a row-major 3x4 pose matrix, 12 values");
  std::vector<Eigen::Matrix4d> poses;
  for (const std::vector<double>& row : table.rows) poses.push_back(matrix_from_row(row));
  return poses;
}

std::vector<Motion> read_motions(const std::filesystem::path& file) {
  const NumericTable table = read_numeric_table(file, 6, "tx ty tz rx ry rz");
  std::vector<Motion> motions;
  for (const std::vector<double>& row : table.rows) {
    Motion m;
    for (int i = 0; i < 6; ++i) m[i] = static_cast<float>(row[i]);
    motions.push_back(m);
  }
  return motions;
}

std::vector<double> read_timestamps(const std::filesystem::path& file, double units_per_second) {
  std::vector<double> seconds;
  for_each_data_line(file, "a timestamp in the first column",
                     [&](const std::vector<std::string_view>& tokens, std::size_t line_number) {
    // Up to a comma too: EuRoC's cam0/data.csv is `timestamp [ns],filename`.
    const std::string first(tokens[0].substr(0, tokens[0].find(',')));
    const std::optional<double> value = parse_number(first);
    if (!value)
      throw TrajectoryFileError(file, line_number, "'" + first + "' is not a number (expected a timestamp in the "
                                                   "first column)");
    if (!std::isfinite(*value)) throw TrajectoryFileError(file, line_number, "timestamp '" + first + "' is not finite");
    const double t = *value / units_per_second;
    // Compared after the conversion: two times that round to one double would be one time in the output.
    if (!seconds.empty() && !(t > seconds.back()))
      throw TrajectoryFileError(file, line_number, "timestamp " + first + " is not later than the one before it; "
                                                   "timestamps must increase strictly");
    seconds.push_back(t);
  });
  return seconds;
}

GroundTruth read_ground_truth(const std::filesystem::path& file, GtFormat format) {
  switch (format) {
    case GtFormat::TartanAir: return {read_tartan_air_poses(file), {}};
    case GtFormat::AirDos: return read_timestamped_poses(file, "timestamp tx ty tz qx qy qz qw");
    case GtFormat::Tum: return read_timestamped_poses(file, "t tx ty tz qx qy qz qw (TUM)");
    case GtFormat::Kitti: {
      GroundTruth gt;
      for (const Eigen::Matrix4d& camera_pose : read_kitti_poses(file)) gt.poses.push_back(transform_to_pose(camera_to_ned(camera_pose)));
      return gt;
    }
  }
  throw std::invalid_argument("unknown ground-truth format");
}

void write_tartan_air_poses(const std::filesystem::path& file, const std::vector<PoseQuat>& poses) {
  std::vector<std::string> lines;
  for (const PoseQuat& pose : poses) lines.push_back(pose_line(pose));
  write_lines(file, lines);
}

void write_tum_poses(const std::filesystem::path& file, const std::vector<PoseQuat>& poses,
                   const std::vector<double>& timestamps) {
  if (!timestamps.empty() && timestamps.size() != poses.size())
    throw std::invalid_argument("write_tum_poses: " + std::to_string(timestamps.size()) + " timestamps for " +
                                std::to_string(poses.size()) + " poses");
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    std::string line;
    append_shortest(line, timestamps.empty() ? static_cast<double>(i) : timestamps[i]);
    lines.push_back(line + ' ' + pose_line(poses[i]));
  }
  write_lines(file, lines);
}

void write_kitti_poses(const std::filesystem::path& file, const std::vector<Eigen::Matrix4d>& poses) {
  std::vector<std::string> lines;
  for (const Eigen::Matrix4d& T : poses) {
    std::string line;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) append_scientific(line, T(r, c));
    lines.push_back(line);
  }
  write_lines(file, lines);
}

void write_motions(const std::filesystem::path& file, const std::vector<Motion>& motions) {
  std::vector<std::string> lines;
  for (const Motion& m : motions) {
    std::string line;
    for (int i = 0; i < 6; ++i) append_scientific(line, m[i]);
    lines.push_back(line);
  }
  write_lines(file, lines);
}

std::string result_name(std::string_view dataset, std::string_view vo_model_name, std::string_view test_dir) {
  const std::string_view model_stem = vo_model_name.substr(0, vo_model_name.find('.'));
  const std::size_t slash = test_dir.rfind('/');
  const std::string_view last_component = slash == std::string_view::npos ? test_dir : test_dir.substr(slash + 1);
  return std::string(dataset) + "_" + std::string(model_stem) + "_" + std::string(last_component);
}

}  // namespace dytanvo
