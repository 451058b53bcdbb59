#include "dytanvo/input/captured_stderr.h"

#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <regex>

namespace dytanvo {

CapturedStderr::CapturedStderr() {
  std::fflush(stderr);
  char name[] = "/tmp/dytanvo-stderr-XXXXXX";
  capture_ = mkstemp(name);
  if (capture_ < 0) return;  // nothing diverted: the library's text reaches the terminal as before
  unlink(name);
  saved_ = dup(STDERR_FILENO);
  if (saved_ < 0 || dup2(capture_, STDERR_FILENO) < 0) {
    if (saved_ >= 0) close(saved_);
    close(capture_);
    saved_ = capture_ = -1;
  }
}

CapturedStderr::~CapturedStderr() {
  restore();
  if (capture_ >= 0) close(capture_);
}

void CapturedStderr::restore() {
  if (saved_ < 0) return;
  std::fflush(stderr);
  dup2(saved_, STDERR_FILENO);
  close(saved_);
  saved_ = -1;
}

std::string CapturedStderr::take(size_t max_chars) {
  restore();
  std::string text;
  if (capture_ < 0 || lseek(capture_, 0, SEEK_SET) < 0) return text;
  char buffer[4096];
  bool space = false;
  for (ssize_t n; text.size() < max_chars && (n = read(capture_, buffer, sizeof buffer)) > 0;)
    for (ssize_t i = 0; i < n && text.size() < max_chars; ++i) {
      const unsigned char c = static_cast<unsigned char>(buffer[i]);
      if (std::isspace(c)) {
        space = !text.empty();
        continue;
      }
      if (space) text += ' ';
      space = false;
      text += std::isprint(c) ? char(c) : '?';
    }
  // FFmpeg starts its lines with "[component @ 0xADDRESS] ": an address means nothing to the user.
  static const std::regex ffmpeg_prefix(R"(\[[^\]]* @ 0x[0-9a-fA-F]+\] ?)");
  return std::regex_replace(text, ffmpeg_prefix, "");
}

}  // namespace dytanvo
