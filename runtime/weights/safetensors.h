// Memory-mapped reader for the safetensors format (header length, JSON header, raw data).
// The file is untrusted: every offset and shape is checked against the mapped size.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/weights/dtype.h"

namespace dytanvo::weights {

struct TensorInfo {
  std::string name;
  DType dtype = DType::F32;
  std::vector<int64_t> shape;
  std::span<const std::byte> bytes;  // points into the mapping, little-endian

  int64_t numel() const;
};

class MappedFile;

// Tensors are listed in data order; the data section must be covered exactly (no gaps, no
// overlaps, nothing after the last tensor), as the safetensors specification requires.
class SafetensorsFile {
 public:
  // Throws WeightError naming the file and what is wrong.
  static SafetensorsFile open(const std::filesystem::path& path);
  // Parses an in-memory image (used by the fuzzer); `data` must outlive the result.
  static SafetensorsFile parse(std::span<const std::byte> data, std::string source_name);

  const std::vector<TensorInfo>& tensors() const { return tensors_; }
  const TensorInfo* find(std::string_view name) const;
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const std::string& source_name() const { return source_name_; }

 private:
  std::shared_ptr<MappedFile> mapping_;
  std::string source_name_;
  std::vector<TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

// Writes tensors (data given as raw little-endian bytes) in order, with metadata.
struct TensorToWrite {
  std::string name;
  DType dtype;
  std::vector<int64_t> shape;
  std::span<const std::byte> bytes;
};
void write_safetensors(const std::filesystem::path& path, const std::vector<TensorToWrite>& tensors,
                       const std::map<std::string, std::string>& metadata);

}  // namespace dytanvo::weights
