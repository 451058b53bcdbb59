#include "runtime/weights/safetensors.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

namespace dytanvo::weights {

// Read-only mapping of a whole file; unmapped when the last reader lets go.
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path) {
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw WeightError(path.string() + ": cannot open: " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw WeightError(path.string() + ": not a regular file");
    }
    size_ = static_cast<size_t>(st.st_size);
    if (size_ > 0) {
      data_ = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      if (data_ == MAP_FAILED) {
        ::close(fd);
        throw WeightError(path.string() + ": mmap failed: " + std::strerror(errno));
      }
    }
    ::close(fd);
  }
  ~MappedFile() {
    if (data_ && data_ != MAP_FAILED) ::munmap(data_, size_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::span<const std::byte> bytes() const { return {static_cast<const std::byte*>(data_), size_}; }

 private:
  void* data_ = nullptr;
  size_t size_ = 0;
};

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

namespace {

uint64_t read_u64_le(const std::byte* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<uint8_t>(p[i]);
  return v;
}

// Element count with overflow detection; shapes come from an untrusted header.
bool checked_numel(const std::vector<int64_t>& shape, uint64_t& out) {
  uint64_t n = 1;
  for (int64_t d : shape) {
    if (d < 0) return false;
    if (d != 0 && n > std::numeric_limits<uint64_t>::max() / static_cast<uint64_t>(d)) return false;
    n *= static_cast<uint64_t>(d);
  }
  out = n;
  return true;
}

TensorInfo parse_entry(const std::string& source, const std::string& name, const nlohmann::json& e,
                       std::span<const std::byte> data) {
  auto fail = [&](const std::string& what) -> WeightError {
    return WeightError(source + ": tensor '" + name + "': " + what);
  };
  if (!e.is_object()) throw fail("header entry is not an object");
  if (!e.contains("dtype") || !e["dtype"].is_string()) throw fail("missing string 'dtype'");
  if (!e.contains("shape") || !e["shape"].is_array()) throw fail("missing array 'shape'");
  if (!e.contains("data_offsets") || !e["data_offsets"].is_array() || e["data_offsets"].size() != 2)
    throw fail("'data_offsets' must be an array of two integers");
  TensorInfo t;
  t.name = name;
  const std::string dt = e["dtype"].get<std::string>();
  if (!parse_dtype_name(dt, t.dtype)) throw fail("unsupported dtype '" + dt + "'");
  for (const auto& d : e["shape"]) {
    if (!d.is_number_unsigned()) throw fail("shape entries must be non-negative integers");
    const uint64_t v = d.get<uint64_t>();
    if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) throw fail("shape entry too large");
    t.shape.push_back(static_cast<int64_t>(v));
  }
  const auto& off = e["data_offsets"];
  if (!off[0].is_number_unsigned() || !off[1].is_number_unsigned())
    throw fail("'data_offsets' must be non-negative integers");
  const uint64_t begin = off[0].get<uint64_t>(), end = off[1].get<uint64_t>();
  if (begin > end || end > data.size())
    throw fail("data_offsets [" + std::to_string(begin) + ", " + std::to_string(end) +
               ") outside the data section of " + std::to_string(data.size()) + " bytes");
  uint64_t numel = 0;
  if (!checked_numel(t.shape, numel) || numel > std::numeric_limits<uint64_t>::max() / dtype_size(t.dtype))
    throw fail("shape element count overflows");
  if (numel * dtype_size(t.dtype) != end - begin)
    throw fail("shape and dtype need " + std::to_string(numel * dtype_size(t.dtype)) + " bytes but offsets span " +
               std::to_string(end - begin));
  t.bytes = data.subspan(begin, end - begin);
  return t;
}

}  // namespace

SafetensorsFile SafetensorsFile::open(const std::filesystem::path& path) {
  auto mapping = std::make_shared<MappedFile>(path);
  SafetensorsFile f = parse(mapping->bytes(), path.string());
  f.mapping_ = std::move(mapping);
  return f;
}

SafetensorsFile SafetensorsFile::parse(std::span<const std::byte> data, std::string source_name) {
  SafetensorsFile f;
  f.source_name_ = std::move(source_name);
  const std::string& src = f.source_name_;
  if (data.size() < 8) throw WeightError(src + ": too short for a safetensors header (" + std::to_string(data.size()) + " bytes)");
  const uint64_t header_len = read_u64_le(data.data());
  if (header_len > data.size() - 8)
    throw WeightError(src + ": safetensors header length " + std::to_string(header_len) + " exceeds the file size " +
                      std::to_string(data.size()));
  const auto* header_begin = reinterpret_cast<const char*>(data.data() + 8);
  nlohmann::json header = nlohmann::json::parse(header_begin, header_begin + header_len, nullptr, false);
  if (header.is_discarded() || !header.is_object()) throw WeightError(src + ": safetensors header is not a JSON object");
  const auto body = data.subspan(8 + header_len);
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") {
      if (!it.value().is_object()) throw WeightError(src + ": __metadata__ is not an object");
      for (auto m = it.value().begin(); m != it.value().end(); ++m) {
        if (!m.value().is_string()) throw WeightError(src + ": __metadata__ value '" + m.key() + "' is not a string");
        f.metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    f.tensors_.push_back(parse_entry(src, it.key(), it.value(), body));
  }
  // Keep file order: sort by data offset so listings match the writer's order.
  std::stable_sort(f.tensors_.begin(), f.tensors_.end(),
                   [](const TensorInfo& a, const TensorInfo& b) { return a.bytes.data() < b.bytes.data(); });
  return f;
}

const TensorInfo* SafetensorsFile::find(std::string_view name) const {
  for (const auto& t : tensors_)
    if (t.name == name) return &t;
  return nullptr;
}

void write_safetensors(const std::filesystem::path& path, const std::vector<TensorToWrite>& tensors,
                       const std::map<std::string, std::string>& metadata) {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  uint64_t offset = 0;
  for (const auto& t : tensors) {
    header[t.name] = {{"dtype", std::string(dtype_name(t.dtype))},
                      {"shape", t.shape},
                      {"data_offsets", {offset, offset + t.bytes.size()}}};
    offset += t.bytes.size();
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // the format recommends 8-byte aligned data
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw WeightError(path.string() + ": cannot open for writing");
  uint64_t n = text.size();
  std::byte len[8];
  for (int i = 0; i < 8; ++i) len[i] = static_cast<std::byte>((n >> (8 * i)) & 0xff);
  out.write(reinterpret_cast<const char*>(len), 8);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  for (const auto& t : tensors) out.write(reinterpret_cast<const char*>(t.bytes.data()), static_cast<std::streamsize>(t.bytes.size()));
  if (!out.flush()) throw WeightError(path.string() + ": write failed");
}

}  // namespace dytanvo::weights
