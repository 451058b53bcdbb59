// Image and video libraries (libpng, libjpeg, FFmpeg, OpenCV's own log) write their complaints
// straight to the process's stderr. CapturedStderr diverts fd 2 for the duration of one library
// call, so that a damaged file gives the user one clear line (with the library's reason folded
// into it) instead of that noise.
#pragma once

#include <string>

namespace dytanvo {

class CapturedStderr {
 public:
  CapturedStderr();   // from here, what is written to fd 2 goes to a temporary file
  ~CapturedStderr();  // restores fd 2 (the captured text is dropped unless taken)
  CapturedStderr(const CapturedStderr&) = delete;
  CapturedStderr& operator=(const CapturedStderr&) = delete;

  // Restores fd 2 and returns what was written meanwhile, as one line: whitespace runs folded,
  // FFmpeg's "[component @ 0x...]" prefixes dropped, at most `max_chars` characters.
  std::string take(size_t max_chars = 200);

 private:
  void restore();
  int saved_ = -1;
  int capture_ = -1;
};

}  // namespace dytanvo
