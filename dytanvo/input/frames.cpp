#include "dytanvo/input/frames.h"

#include <algorithm>
#include <cctype>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "dytanvo/input/captured_stderr.h"
#include "dytanvo/input/input_error.h"

namespace fs = std::filesystem;

namespace dytanvo {

// ---------------------------------------------------------------- frame list

bool is_frame_file_name(std::string_view name) {
  auto ends_with = [&](std::string_view suffix) {
    return name.size() >= suffix.size() && name.substr(name.size() - suffix.size()) == suffix;
  };
  return ends_with(".png") || ends_with(".jpg") || ends_with(".jpeg");
}

namespace {

std::string lower(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) out.push_back(char(std::tolower(static_cast<unsigned char>(c))));
  return out;
}

// A folder's frame files (sorted) and the names only a case-insensitive filter would take,
// listed in one pass.
struct FrameFolder {
  std::vector<std::string> files, case_skipped;
};

FrameFolder scan_frame_folder(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError("frame folder '" + dir + "' does not exist");
  if (!fs::is_directory(dir, ec)) throw InputError("'" + dir + "' is not a folder");
  FrameFolder folder;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const bool frame = is_frame_file_name(name), case_only = !frame && is_frame_file_name(lower(name));
    if ((frame || case_only) && entry.is_regular_file(ec))
      (frame ? folder.files : folder.case_skipped).push_back(frame ? dir + "/" + name : name);
  }
  if (ec) throw InputError("cannot list frame folder '" + dir + "': " + ec.message());
  // std::string compares bytes as unsigned char: the order of Python's str sort for UTF-8.
  std::sort(folder.files.begin(), folder.files.end());
  std::sort(folder.case_skipped.begin(), folder.case_skipped.end());
  if (folder.files.empty())
    throw InputError("no .png/.jpg/.jpeg frames in '" + dir + "'" +
                     (folder.case_skipped.empty() ? "" : " (extensions are case-sensitive, as in the reference: '" +
                                                             folder.case_skipped[0] + "' is not read)"));
  return folder;
}

}  // namespace

std::vector<std::string> list_frame_files(const std::string& dir) { return scan_frame_folder(dir).files; }

// ---------------------------------------------------------------- loading

namespace {

enum class Kind { Colour8, Grayscale, Deep, Unknown };

// What a frame file's header says, read before decoding it.
struct Sniffed {
  Kind kind = Kind::Unknown;
  uint64_t width = 0, height = 0;  // 0: not read
};

std::vector<uint8_t> read_head(const std::string& path, size_t max_bytes) {
  std::ifstream f(path, std::ios::binary);
  std::vector<uint8_t> bytes(max_bytes);
  f.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(max_bytes));
  bytes.resize(size_t(f.gcount()));
  return bytes;
}

uint64_t big_endian(const std::vector<uint8_t>& b, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = v << 8 | b[at + i];
  return v;
}

// PNG IHDR: width and height at bytes 16 and 20, bit depth at 24, colour type at 25 (0 grey,
// 4 grey+alpha).
Sniffed sniff_png(const std::vector<uint8_t>& b) {
  if (b.size() < 26) return {};
  Sniffed s{Kind::Colour8, big_endian(b, 16, 4), big_endian(b, 20, 4)};
  if (b[24] == 16) s.kind = Kind::Deep;
  else if (b[25] == 0 || b[25] == 4) s.kind = Kind::Grayscale;
  return s;
}

// JPEG: walk the marker segments to the first SOFn and read its precision, size and component
// count.
Sniffed sniff_jpeg(const std::string& path) {
  const auto b = read_head(path, 1 << 20);
  size_t at = 2;
  while (at + 4 <= b.size()) {
    if (b[at] != 0xFF) return {};
    const uint8_t marker = b[at + 1];
    if (marker == 0xFF) { ++at; continue; }  // fill byte
    const size_t length = size_t(b[at + 2]) << 8 | b[at + 3];
    const bool is_sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (is_sof) {
      if (at + 10 > b.size()) return {};
      Sniffed s{Kind::Colour8, big_endian(b, at + 7, 2), big_endian(b, at + 5, 2)};
      if (b[at + 4] > 8) s.kind = Kind::Deep;
      else if (b[at + 9] == 1) s.kind = Kind::Grayscale;
      return s;
    }
    at += 2 + length;
  }
  return {};
}

Sniffed sniff_image(const std::string& path) {
  const auto head = read_head(path, 32);
  static const std::array<uint8_t, 8> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (head.size() >= 8 && std::equal(png.begin(), png.end(), head.begin())) return sniff_png(head);
  if (head.size() >= 3 && head[0] == 0xFF && head[1] == 0xD8 && head[2] == 0xFF) return sniff_jpeg(path);
  return {};
}

// OpenCV's decoders refuse images over 2^30 pixels (CV_IO_MAX_IMAGE_PIXELS) with an assertion.
constexpr uint64_t kMaxDecodedPixels = uint64_t(1) << 30;

// cv::imread (default flags, as the reference: 8-bit, 3 channels, BGR) with the decoders' noise
// captured: a file it cannot decode is one InputError naming it, with the decoder's reason.
cv::Mat decode_frame(const std::string& path) {
  cv::Mat img;
  std::string reason;
  CapturedStderr noise;
  try {
    img = cv::imread(path);
  } catch (const cv::Exception& e) {
    reason = e.err;
  }
  const std::string said = noise.take();
  if (img.empty()) {
    if (reason.empty()) reason = said.empty() ? "not a readable image" : said;
    throw InputError("cannot read frame '" + path + "' (" + reason + ")");
  }
  return img;
}

}  // namespace

cv::Mat load_frame(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError("frame '" + path + "' does not exist");
  // imread's default flags would silently drop a deep frame to 8 bits; refuse it instead.
  // Grayscale frames become BGR with equal channels, as the reference's cv2.imread makes them.
  const Sniffed header = sniff_image(path);
  if (header.kind == Kind::Deep)
    throw InputError("frame '" + path + "' has more than 8 bits per channel; 8-bit frames are required");
  if (header.width * header.height > kMaxDecodedPixels)
    throw InputError("frame '" + path + "': its header claims " + std::to_string(header.width) + "x" +
                     std::to_string(header.height) + " pixels, more than the 2^30 the decoder accepts (a damaged "
                     "file?)");
  cv::Mat img = decode_frame(path);
  if (img.type() != CV_8UC3) throw InputError("frame '" + path + "' did not decode to 8-bit BGR");
  return img;
}

// ---------------------------------------------------------------- sources and pairs

namespace {

// FFmpeg only (OpenCV would try GStreamer next, which only adds noise for what FFmpeg refuses).
void open_video(cv::VideoCapture& video, const std::string& path) {
  CapturedStderr noise;
  bool opened = false;
  try {
    opened = video.open(path, cv::CAP_FFMPEG);
  } catch (const cv::Exception&) {
  }
  const std::string said = noise.take();
  if (!opened)
    throw InputError("cannot open video '" + path + "' (" +
                     (said.empty() ? std::string("not a video FFmpeg can decode") : said) + ")");
}

// The next frame; false at the end. A video that ends more than a frame before the count its
// header announces is cut or damaged: an InputError, so the run says so (the pairs before it are
// kept).
bool read_video_frame(cv::VideoCapture& video, cv::Mat& img, const std::string& path, size_t frames_read) {
  CapturedStderr noise;
  bool read = false;
  try {
    read = video.read(img) && !img.empty();
  } catch (const cv::Exception&) {
  }
  const std::string said = noise.take();
  if (read) return true;
  const double announced = video.get(cv::CAP_PROP_FRAME_COUNT);
  if (std::isfinite(announced) && double(frames_read) + 1 < announced)
    throw InputError("video '" + path + "' ended after " + std::to_string(frames_read) + " of the " +
                     std::to_string(int64_t(announced)) + " frames its header announces: the file is cut or damaged" +
                     (said.empty() ? "" : " (" + said + ")"));
  return false;
}

}  // namespace

struct FrameSource::State {
  std::string path;
  std::vector<std::string> files;  // folder mode
  std::vector<std::string> case_skipped;
  cv::VideoCapture video;          // video mode
  bool is_video = false;
  std::size_t next_index = 0;
  std::optional<cv::Size> first_size;
};

FrameSource::FrameSource(std::unique_ptr<State> state) : state_(std::move(state)) {}
FrameSource::FrameSource(FrameSource&&) noexcept = default;
FrameSource& FrameSource::operator=(FrameSource&&) noexcept = default;
FrameSource::~FrameSource() = default;

FrameSource FrameSource::open(const std::string& path) {
  auto s = std::make_unique<State>();
  s->path = path;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError("frames path '" + path + "' does not exist");
  if (fs::is_directory(path, ec)) {
    FrameFolder folder = scan_frame_folder(path);
    s->files = std::move(folder.files);
    s->case_skipped = std::move(folder.case_skipped);
  } else {
    s->is_video = true;
    open_video(s->video, path);
  }
  return FrameSource(std::move(s));
}

const std::string& FrameSource::path() const { return state_->path; }
const std::vector<std::string>& FrameSource::case_skipped() const { return state_->case_skipped; }

std::optional<std::size_t> FrameSource::frame_count() const {
  if (state_->is_video) return std::nullopt;  // container frame counts are not reliable
  return state_->files.size();
}

std::optional<double> FrameSource::frames_per_second() const {
  if (!state_->is_video) return std::nullopt;
  const double fps = state_->video.get(cv::CAP_PROP_FPS);
  if (!std::isfinite(fps) || fps <= 0) return std::nullopt;
  return fps;
}

bool FrameSource::next(Frame& out) {
  State& s = *state_;
  cv::Mat img;
  std::string name;
  if (s.is_video) {
    if (!read_video_frame(s.video, img, s.path, s.next_index)) return false;
    name = s.path + "#" + std::to_string(s.next_index);
    if (img.type() != CV_8UC3) throw InputError("video frame " + name + " is not 8-bit BGR");
  } else {
    if (s.next_index >= s.files.size()) return false;
    name = s.files[s.next_index];
    img = load_frame(name);
  }
  if (!s.first_size) s.first_size = img.size();
  if (img.size() != *s.first_size)
    throw InputError("frame '" + name + "' is " + size_text(img.size()) + " but the first frame is " +
                     size_text(*s.first_size) + "; all frames must have the same size");
  out.index = s.next_index++;
  out.name = std::move(name);
  out.bgr = std::move(img);
  return true;
}

bool FramePairs::next(FramePair& out) {
  if (!previous_) {
    Frame first;
    if (!source_.next(first)) throw InputError("'" + source_.path() + "' has no frames");
    previous_ = std::move(first);
  }
  Frame second;
  if (!source_.next(second)) {
    if (pairs_ == 0) throw InputError("'" + source_.path() + "' has a single frame; at least two are needed");
    return false;
  }
  out.index = pairs_++;
  out.first = std::move(*previous_);
  previous_ = second;  // cv::Mat copies share pixels: no second decode, no deep copy
  out.second = std::move(second);
  return true;
}

}  // namespace dytanvo
