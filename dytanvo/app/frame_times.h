// The time of every frame of a run, the first column of the TUM trajectory files: --timestamps
// FILE (read and checked before any device work), else a video's frame rate, else the frame index.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "dytanvo/app/run_options.h"
#include "dytanvo/input/frames.h"

namespace dytanvo::app {

class FrameTimes {
 public:
  // UsageError for --timestamps-unit without --timestamps, a file the reader refuses, or one with
  // a count other than the run's frames where the folder says how many (with --max-frames N: at
  // least min(N, frames)).
  static FrameTimes choose(const RunOptions& o, const FrameSource& frames);
  // The first `frames` times in seconds (frame indices where nothing gives times); UsageError when
  // --timestamps holds fewer (a video, whose length is only known at its end).
  std::vector<double> first(std::size_t frames) const;

 private:
  std::string file_;            // --timestamps, or empty
  std::vector<double> given_;   // its times in seconds
  double frames_per_second_ = 1;  // without the file: a video's frame rate, or 1 (t = the index)
};

}  // namespace dytanvo::app
