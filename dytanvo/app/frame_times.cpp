#include "dytanvo/app/frame_times.h"

#include <algorithm>

#include "dytanvo/eval/trajectory_io.h"

namespace dytanvo::app {
namespace {

double units_per_second(const std::string& unit) {
  if (unit == "s") return 1;
  if (unit == "ms") return 1e3;
  if (unit == "us") return 1e6;
  if (unit == "ns") return 1e9;
  throw UsageError("--timestamps-unit " + unit + ": expected s, ms, us or ns");
}

std::string count_mismatch(const std::string& file, std::size_t times, std::size_t frames) {
  return "--timestamps " + file + ": has " + std::to_string(times) + " timestamps, but the run has " +
         std::to_string(frames) + " frames";
}

// As --gt: the folder's frame count must match; with --max-frames the first times are used.
void check_count(const RunOptions& o, std::size_t times, std::optional<std::size_t> frame_count) {
  if (!frame_count) return;
  std::size_t frames = *frame_count;
  if (o.max_frames > 0) frames = std::min(frames, std::size_t(o.max_frames));
  const bool fits = o.max_frames > 0 ? times >= frames : times == frames;
  if (!fits) throw UsageError(count_mismatch(o.timestamps, times, frames));
}

}  // namespace

FrameTimes FrameTimes::choose(const RunOptions& o, const FrameSource& frames) {
  FrameTimes times;
  if (o.timestamps.empty()) {
    if (o.timestamps_unit_given)
      throw UsageError("--timestamps-unit " + o.timestamps_unit + " is given without --timestamps FILE");
    if (const auto fps = frames.frames_per_second()) times.frames_per_second_ = *fps;
    return times;
  }
  try {
    times.given_ = read_timestamps(o.timestamps, units_per_second(o.timestamps_unit));
  } catch (const TrajectoryFileError& e) {
    throw UsageError(std::string("--timestamps: ") + e.what());
  }
  times.file_ = o.timestamps;
  check_count(o, times.given_.size(), frames.frame_count());
  return times;
}

std::vector<double> FrameTimes::first(std::size_t frames) const {
  if (file_.empty()) {
    std::vector<double> times(frames);
    // Divided, not multiplied by 1 / fps: 3 / 10. is 0.3, 3 * 0.1 is not.
    for (std::size_t i = 0; i < frames; ++i) times[i] = double(i) / frames_per_second_;
    return times;
  }
  if (given_.size() < frames) throw UsageError(count_mismatch(file_, given_.size(), frames));
  return {given_.begin(), given_.begin() + std::ptrdiff_t(frames)};
}

}  // namespace dytanvo::app
