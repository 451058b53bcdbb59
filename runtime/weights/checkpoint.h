// Reader for PyTorch checkpoints written by torch.save: the zip format (torch >= 1.6) and the
// legacy format (`_use_new_zipfile_serialization=False`). Nothing in the file is executed: the
// pickles go through the restricted unpickler of pickle.h.
//
// Naming: nested dicts are flattened with '.', a top-level `state_dict` entry is unwrapped
// (its keys keep their own names), and a leading `module.` (DataParallel) is removed; two
// entries that end up with the same name are refused.
// Numeric lists and numpy arrays become tensors (F64 / I64 / their numpy dtype); other plain
// values (ints, floats, strings, None) are kept in metadata() as JSON text.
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

class MappedFile;
namespace pickle {
struct Arena;
}

struct CheckpointTensor {
  std::string name;
  DType dtype = DType::F32;
  std::vector<int64_t> shape;

  // Where the elements are: a strided view into `storage` (bytes of the whole storage).
  std::span<const std::byte> storage;
  uint64_t offset = 0;            // elements
  std::vector<int64_t> strides;   // elements
  bool byteswap = false;          // the file was written on a big-endian machine

  int64_t numel() const;
  bool is_contiguous() const;
};

struct CheckpointOptions {
  bool verify_crc = true;  // zip format: check every entry's CRC-32 (the fuzzer turns it off)
};

class Checkpoint {
 public:
  enum class Format { Zip, Legacy };

  // Throws WeightError naming the file and what was expected.
  static Checkpoint open(const std::filesystem::path& path, const CheckpointOptions& options = {});
  // Parses an in-memory image; `data` must outlive the result.
  static Checkpoint parse(std::span<const std::byte> data, std::string source_name,
                          const CheckpointOptions& options = {});

  Format format() const { return format_; }
  const std::string& source_name() const { return source_name_; }
  const std::vector<CheckpointTensor>& tensors() const { return tensors_; }
  const CheckpointTensor* find(std::string_view name) const;
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  // The elements in row-major order, little-endian, in the tensor's own dtype.
  std::vector<std::byte> contiguous_bytes(const CheckpointTensor& t) const;
  std::vector<float> to_float32(const CheckpointTensor& t) const;

 private:
  friend class CheckpointBuilder;
  Format format_ = Format::Zip;
  std::string source_name_;
  std::shared_ptr<MappedFile> mapping_;
  std::shared_ptr<pickle::Arena> arena_;  // owns bytes of values that came from the pickle itself
  std::vector<CheckpointTensor> tensors_;
  std::map<std::string, std::string> metadata_;
};

// True when the bytes start like a torch.save file (zip local header or legacy magic pickle).
bool looks_like_checkpoint(std::span<const std::byte> data);

// "module.x" -> "x"; other names unchanged.
std::string strip_module_prefix(std::string_view name);

}  // namespace dytanvo::weights
