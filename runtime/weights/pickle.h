// Restricted unpickler for PyTorch state-dict pickles.
//
// It interprets only the opcodes that torch.save emits for tensors, dicts, lists and plain
// numbers, and "calls" only an allowlist of globals, each of which is replaced by a data-only
// constructor below (nothing from the file is ever executed). The input is untrusted: every
// length, index and count is checked, and the value graph it builds is owned by an arena so
// that reference cycles built by a hostile file cannot leak.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "runtime/weights/dtype.h"

namespace dytanvo::weights::pickle {

constexpr size_t kMaxDims = 64;  // tensor rank accepted from a file
// Objects one pickle may create. Real state dicts need ~20 per tensor (MiDaS: ~15k in all);
// the bound keeps a hostile pickle's memory (~100 bytes per object) in check.
constexpr size_t kMaxValues = 4'000'000;

enum class Kind : uint8_t {
  None,
  Bool,
  Int,       // fits int64
  BigInt,    // LONG1 wider than 64 bits: `text` holds the little-endian two's-complement bytes
  Float,
  Str,       // UTF-8
  Bytes,
  Tuple,
  List,
  Dict,      // `items` alternates key, value, in insertion order (as SETITEM(S) delivered them)
  Global,    // `text` = "module.name" of an allowlisted class or function
  Storage,   // a persistent-id storage reference, `index` into Arena::storages
  Tensor,    // `index` into Arena::tensors
  NdArray,   // numpy array, `index` into Arena::arrays
  NpDType,   // numpy dtype, `index` into Arena::dtypes
};

struct Value {
  Kind kind = Kind::None;
  bool boolean = false;
  int64_t integer = 0;
  double real = 0.0;
  size_t index = 0;
  std::string text;
  std::vector<Value*> items;
};

struct StorageRef {
  DType dtype = DType::F32;
  std::string key;
  uint64_t numel = 0;        // elements, as declared by the pickle
  uint64_t view_offset = 0;  // legacy storage views: element offset into the root storage
};

struct TensorRef {
  const Value* storage = nullptr;  // Kind::Storage
  uint64_t offset = 0;             // in elements
  std::vector<int64_t> sizes;
  std::vector<int64_t> strides;
};

struct NumpyDType {
  DType dtype = DType::F64;
  bool big_endian = false;
};

struct NumpyArray {
  NumpyDType dtype;
  std::vector<int64_t> shape;
  bool fortran_order = false;
  std::string data;  // raw element bytes
  bool built = false;
};

// Owns every value of one unpickling run; pointers stay valid while the arena lives.
struct Arena {
  std::deque<Value> values;
  std::deque<StorageRef> storages;
  std::deque<TensorRef> tensors;
  std::deque<NumpyArray> arrays;
  std::deque<NumpyDType> dtypes;
  std::deque<std::string> literals;  // bytes of tensors built from plain lists (checkpoint.cpp)

  Value* make(Kind kind);
};

// Turns the persistent-id tuple of a BINPERSID into a storage value (format specific:
// the zip and legacy layouts differ). Throws WeightError for a malformed id.
using PersistentLoader = std::function<Value*(const Value& pid, Arena& arena)>;

struct Result {
  Value* root = nullptr;
  size_t end_offset = 0;  // first byte after STOP
};

// Unpickles `data` from its start up to the first STOP. `source` names the file in errors.
// Throws WeightError naming the opcode or global for anything outside the allowlist.
Result unpickle(std::span<const std::byte> data, Arena& arena, const PersistentLoader& persistent_load,
                const std::string& source);

// Maps "torch.FloatStorage" etc. to a dtype.
std::optional<DType> storage_dtype(const std::string& global_name);

}  // namespace dytanvo::weights::pickle
