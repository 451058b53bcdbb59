#include "runtime/weights/safetensors.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "runtime/weights/mapped_file.h"

namespace dytanvo::weights {

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

namespace {

// Same bound as the reference implementation: a larger header is not a weight file.
constexpr uint64_t kMaxHeaderSize = 100ull << 20;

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
                      std::to_string(data.size()) + " (not a safetensors file, or truncated)");
  if (header_len > kMaxHeaderSize)
    throw WeightError(src + ": safetensors header length " + std::to_string(header_len) + " exceeds the 100 MiB limit");
  const auto* header_begin = reinterpret_cast<const char*>(data.data() + 8);
  nlohmann::json header = nlohmann::json::parse(header_begin, header_begin + header_len, nullptr, false);
  if (header.is_discarded() || !header.is_object()) throw WeightError(src + ": safetensors header is not a JSON object");
  const auto body = data.subspan(8 + header_len);
  std::vector<std::pair<uint64_t, uint64_t>> ranges;  // data_offsets, in header order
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
    ranges.emplace_back(static_cast<uint64_t>(f.tensors_.back().bytes.data() - body.data()),
                        static_cast<uint64_t>(f.tensors_.back().bytes.data() - body.data()) + f.tensors_.back().bytes.size());
  }
  // Listings follow the data order; the data must be one gap-free, non-overlapping run.
  std::vector<size_t> order(f.tensors_.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return ranges[a] < ranges[b]; });
  uint64_t expected_begin = 0;
  std::vector<TensorInfo> sorted;
  sorted.reserve(order.size());
  for (size_t i : order) {
    if (ranges[i].first != expected_begin)
      throw WeightError(src + ": tensor '" + f.tensors_[i].name + "' starts at data offset " + std::to_string(ranges[i].first) +
                        ", expected " + std::to_string(expected_begin) + " (offsets overlap or leave a gap)");
    expected_begin = ranges[i].second;
    sorted.push_back(std::move(f.tensors_[i]));
  }
  if (expected_begin != body.size())
    throw WeightError(src + ": tensors cover " + std::to_string(expected_begin) + " bytes of a data section of " +
                      std::to_string(body.size()) + " (trailing bytes or truncated)");
  f.tensors_ = std::move(sorted);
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
    uint64_t numel = 0;
    if (!checked_numel(t.shape, numel) || numel * dtype_size(t.dtype) != t.bytes.size())
      throw WeightError(path.string() + ": tensor '" + t.name + "': " + std::to_string(t.bytes.size()) +
                        " bytes do not match its shape and dtype");
    if (t.name == "__metadata__" || header.contains(t.name))
      throw WeightError(path.string() + ": duplicate or reserved tensor name '" + t.name + "'");
    header[t.name] = {{"dtype", std::string(dtype_name(t.dtype))},
                      {"shape", t.shape},
                      {"data_offsets", {offset, offset + t.bytes.size()}}};
    offset += t.bytes.size();
  }
  std::string text;
  try {
    text = header.dump();
  } catch (const nlohmann::json::exception& e) {  // e.g. a name that is not valid UTF-8
    throw WeightError(path.string() + ": cannot encode the header: " + e.what());
  }
  text.append((8 - text.size() % 8) % 8, ' ');  // the format recommends 8-byte aligned data
  // Write next to the target and rename, so that a failed write never leaves a partial file.
  const std::filesystem::path tmp = path.string() + ".partial";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw WeightError(path.string() + ": cannot open for writing");
    const uint64_t n = text.size();
    std::byte len[8];
    for (int i = 0; i < 8; ++i) len[i] = static_cast<std::byte>((n >> (8 * i)) & 0xff);
    out.write(reinterpret_cast<const char*>(len), 8);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const auto& t : tensors)
      out.write(reinterpret_cast<const char*>(t.bytes.data()), static_cast<std::streamsize>(t.bytes.size()));
    if (!out.flush()) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw WeightError(path.string() + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw WeightError(path.string() + ": cannot rename the written file: " + ec.message());
}

}  // namespace dytanvo::weights
