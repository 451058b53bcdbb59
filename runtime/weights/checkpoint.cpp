#include "runtime/weights/checkpoint.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <unordered_map>

#include "runtime/weights/mapped_file.h"
#include "runtime/weights/pickle.h"
#include "runtime/weights/zip_reader.h"

namespace dytanvo::weights {

using pickle::Kind;
using pickle::Value;

namespace {

constexpr std::string_view kModulePrefix = "module.";
constexpr int kMaxNesting = 32;                 // dict/list depth accepted when flattening
constexpr size_t kMaxVisitedValues = 4'000'000;  // stops DAG blow-up through shared memo entries
constexpr uint64_t kMinMaterializeBudget = 64ull << 20;

// The legacy format starts with a pickled int: this magic number, as LONG1's 10 bytes.
constexpr uint8_t kLegacyMagic[10] = {0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19};
constexpr int64_t kLegacyProtocolVersion = 1001;

bool mul_overflows(uint64_t a, uint64_t b, uint64_t& out) { return __builtin_mul_overflow(a, b, &out); }
bool add_overflows(uint64_t a, uint64_t b, uint64_t& out) { return __builtin_add_overflow(a, b, &out); }

// What one storage key refers to: its dtype, element count and (once found) its bytes.
struct StorageInfo {
  DType dtype = DType::F32;
  uint64_t numel = 0;
  std::span<const std::byte> bytes;
  bool has_data = false;
};

struct Literal {
  DType dtype;
  std::vector<int64_t> shape;
  std::string bytes;
};

}  // namespace

// Builds a Checkpoint from one of the two container formats.
class CheckpointBuilder {
 public:
  CheckpointBuilder(std::span<const std::byte> data, std::string source, const CheckpointOptions& options)
      : data_(data), options_(options) {
    ck_.source_name_ = std::move(source);
    ck_.arena_ = std::make_shared<pickle::Arena>();
  }

  Checkpoint build() {
    const Value* root = nullptr;
    if (looks_like_zip(data_)) {
      ck_.format_ = Checkpoint::Format::Zip;
      root = read_zip();
    } else if (data_.size() >= 2 && static_cast<uint8_t>(data_[0]) == 0x80) {
      ck_.format_ = Checkpoint::Format::Legacy;
      root = read_legacy();
    } else {
      fail("not a PyTorch checkpoint: expected a zip archive (torch >= 1.6) or a legacy pickle (magic 0x80 ...)");
    }
    if (root->kind != Kind::Dict) fail("top-level object is not a dict (expected a state dict)");
    flatten_dict(*root, "", 0, true);
    check_materialize_budget();
    return std::move(ck_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw WeightError(ck_.source_name_ + ": " + what); }
  const std::string& src() const { return ck_.source_name_; }
  pickle::Arena& arena() { return *ck_.arena_; }

  // ---- storages ---------------------------------------------------------------------------
  StorageInfo& declare_storage(const std::string& key, DType dtype, uint64_t numel) {
    auto [it, inserted] = storages_.try_emplace(key);
    if (!inserted && (it->second.dtype != dtype || it->second.numel != numel))
      fail("storage '" + key + "' is declared twice with different type or size");
    it->second.dtype = dtype;
    it->second.numel = numel;
    return it->second;
  }

  // Common checks of a persistent id ('storage', <torch.XStorage>, key, location, numel, ...).
  struct StorageId {
    DType dtype;
    std::string key;
    uint64_t numel;
  };
  StorageId parse_storage_id(const Value& pid, size_t expected_size) {
    if (pid.kind != Kind::Tuple || pid.items.size() != expected_size)
      fail("persistent id is not a " + std::to_string(expected_size) + "-tuple");
    const auto& it = pid.items;
    if (it[0]->kind != Kind::Str || it[0]->text != "storage") fail("persistent id is not a storage reference");
    if (it[1]->kind != Kind::Global) fail("storage type is not a class");
    const auto dtype = pickle::storage_dtype(it[1]->text);
    if (!dtype) fail("storage type '" + it[1]->text + "' is not supported");
    if (it[2]->kind != Kind::Str) fail("storage key is not a string");
    if (it[3]->kind != Kind::Str) fail("storage location is not a string");
    if (it[4]->kind != Kind::Int || it[4]->integer < 0) fail("storage size is not a non-negative integer");
    return {*dtype, it[2]->text, static_cast<uint64_t>(it[4]->integer)};
  }

  Value* make_storage_value(DType dtype, const std::string& key, uint64_t numel, uint64_t view_offset) {
    Value* v = arena().make(Kind::Storage);
    v->index = arena().storages.size();
    arena().storages.push_back({dtype, key, numel, view_offset});
    return v;
  }

  // ---- zip format -------------------------------------------------------------------------
  const Value* read_zip() {
    const ZipArchive zip = ZipArchive::parse(data_, src());
    std::string prefix;
    const ZipEntry* pkl = nullptr;
    for (const auto& e : zip.entries()) {
      const size_t slash = e.name.find('/');
      if (slash == std::string::npos || e.name.compare(slash + 1, std::string::npos, "data.pkl") != 0) continue;
      if (pkl) fail("zip: more than one data.pkl");
      pkl = &e;
      prefix = e.name.substr(0, slash + 1);
    }
    if (!pkl) fail("zip archive has no <dir>/data.pkl: not a torch.save checkpoint");
    if (options_.verify_crc)
      for (const auto& e : zip.entries())
        if (crc32(e.data) != e.crc32) fail("zip: CRC mismatch in entry '" + e.name + "' (file corrupted?)");
    read_byteorder(zip, prefix);

    pickle::PersistentLoader loader = [&](const Value& pid, pickle::Arena&) -> Value* {
      const StorageId id = parse_storage_id(pid, 5);
      StorageInfo& info = declare_storage(id.key, id.dtype, id.numel);
      if (!info.has_data) {
        const ZipEntry* e = zip.find(prefix + "data/" + id.key);
        if (!e) fail("storage '" + id.key + "' has no entry " + prefix + "data/" + id.key);
        uint64_t nbytes = 0;
        if (mul_overflows(id.numel, dtype_size(id.dtype), nbytes) || nbytes != e->data.size())
          fail("storage '" + id.key + "' declares " + std::to_string(id.numel) + " elements of " +
               std::string(dtype_name(id.dtype)) + " but its entry has " + std::to_string(e->data.size()) + " bytes");
        info.bytes = e->data;
        info.has_data = true;
      }
      return make_storage_value(id.dtype, id.key, id.numel, 0);
    };
    return pickle::unpickle(pkl->data, arena(), loader, src()).root;
  }

  void read_byteorder(const ZipArchive& zip, const std::string& prefix) {
    const ZipEntry* e = zip.find(prefix + "byteorder");
    if (!e) return;  // absent before torch 1.12: little-endian
    const std::string order(reinterpret_cast<const char*>(e->data.data()), e->data.size());
    if (order == "little") return;
    if (order == "big") {
      byteswap_ = true;
      return;
    }
    fail("zip: byteorder entry is '" + order.substr(0, 16) + "', expected 'little' or 'big'");
  }

  // ---- legacy format ----------------------------------------------------------------------
  const Value* read_legacy() {
    size_t pos = 0;
    const Value* magic = next_pickle(pos, nullptr);
    if (magic->kind != Kind::BigInt || magic->text.size() != sizeof kLegacyMagic ||
        std::memcmp(magic->text.data(), kLegacyMagic, sizeof kLegacyMagic) != 0)
      fail("legacy checkpoint magic number missing: not a PyTorch file");
    const Value* protocol = next_pickle(pos, nullptr);
    if (protocol->kind != Kind::Int || protocol->integer != kLegacyProtocolVersion)
      fail("legacy checkpoint protocol version is not 1001");
    read_sys_info(*next_pickle(pos, nullptr));

    pickle::PersistentLoader loader = [&](const Value& pid, pickle::Arena&) -> Value* { return legacy_storage(pid); };
    const Value* root = next_pickle(pos, loader);
    const Value* keys = next_pickle(pos, nullptr);
    read_legacy_storages(*keys, pos);
    return root;
  }

  const Value* next_pickle(size_t& pos, const pickle::PersistentLoader& loader) {
    if (pos >= data_.size()) fail("legacy checkpoint truncated: a pickle is missing");
    const auto r = pickle::unpickle(data_.subspan(pos), arena(), loader, src());
    pos += r.end_offset;
    return r.root;
  }

  void read_sys_info(const Value& info) {
    if (info.kind != Kind::Dict) fail("legacy checkpoint: system info is not a dict");
    for (size_t i = 0; i + 1 < info.items.size(); i += 2) {
      const Value* k = info.items[i];
      const Value* v = info.items[i + 1];
      if (k->kind == Kind::Str && k->text == "little_endian" && v->kind == Kind::Bool) byteswap_ = !v->boolean;
    }
  }

  Value* legacy_storage(const Value& pid) {
    const StorageId id = parse_storage_id(pid, 6);
    declare_storage(id.key, id.dtype, id.numel);
    const Value* view = pid.items[5];
    if (view->kind == Kind::None) return make_storage_value(id.dtype, id.key, id.numel, 0);
    // Old storage views: (view_key, offset, view_size) into the root storage.
    if (view->kind != Kind::Tuple || view->items.size() != 3 || view->items[1]->kind != Kind::Int ||
        view->items[2]->kind != Kind::Int || view->items[1]->integer < 0 || view->items[2]->integer < 0)
      fail("legacy storage view metadata is malformed");
    const auto offset = static_cast<uint64_t>(view->items[1]->integer);
    const auto size = static_cast<uint64_t>(view->items[2]->integer);
    if (offset > id.numel || size > id.numel - offset) fail("legacy storage view lies outside storage '" + id.key + "'");
    return make_storage_value(id.dtype, id.key, size, offset);
  }

  // After the key list: per key, an 8-byte little-endian element count and the raw elements.
  void read_legacy_storages(const Value& keys, size_t pos) {
    if (keys.kind != Kind::List) fail("legacy checkpoint: storage key list is not a list");
    for (const Value* k : keys.items) {
      if (k->kind != Kind::Str) fail("legacy checkpoint: storage key is not a string");
      const auto it = storages_.find(k->text);
      if (it == storages_.end()) fail("legacy checkpoint: storage '" + k->text + "' is listed but never used");
      StorageInfo& info = it->second;
      if (info.has_data) fail("legacy checkpoint: storage '" + k->text + "' is listed twice");
      if (data_.size() - pos < 8) fail("truncated: storage '" + k->text + "' has no element count");
      uint64_t count = 0;
      for (size_t i = 8; i-- > 0;) count = (count << 8) | static_cast<uint8_t>(data_[pos + i]);
      pos += 8;
      uint64_t nbytes = 0;
      if (count != info.numel) fail("storage '" + k->text + "' has " + std::to_string(count) + " elements in the file but " +
                                    std::to_string(info.numel) + " in its reference");
      if (mul_overflows(count, dtype_size(info.dtype), nbytes) || nbytes > data_.size() - pos)
        fail("truncated: storage '" + k->text + "' needs " + std::to_string(count) + " elements of " +
             std::string(dtype_name(info.dtype)) + ", only " + std::to_string(data_.size() - pos) + " bytes left");
      info.bytes = data_.subspan(pos, nbytes);
      info.has_data = true;
      pos += nbytes;
    }
  }

  // ---- flattening -------------------------------------------------------------------------
  void visit() {
    if (++visited_ > kMaxVisitedValues) fail("checkpoint structure is too large or self-referencing");
  }

  static std::optional<std::string> key_text(const Value& k) {
    if (k.kind == Kind::Str) return k.text;
    if (k.kind == Kind::Int) return std::to_string(k.integer);
    return std::nullopt;
  }

  void flatten_dict(const Value& dict, const std::string& prefix, int depth, bool top_level) {
    if (depth > kMaxNesting) fail("nesting deeper than " + std::to_string(kMaxNesting) + " levels");
    for (size_t i = 0; i + 1 < dict.items.size(); i += 2) {
      visit();
      const auto key = key_text(*dict.items[i]);
      if (!key) fail("dict key under '" + prefix + "' is not a string");
      // {'state_dict': {...}, 'mean_L': ...}: the state dict's keys are used as they are.
      const bool unwrap = top_level && *key == "state_dict" && dict.items[i + 1]->kind == Kind::Dict;
      const std::string name = unwrap ? prefix : join(prefix, *key);
      flatten_value(*dict.items[i + 1], name, depth + 1, unwrap);
    }
  }

  static std::string join(const std::string& prefix, const std::string& key) {
    return prefix.empty() ? key : prefix + "." + key;
  }

  void flatten_value(const Value& v, const std::string& name, int depth, bool unwrapped) {
    visit();
    if (depth > kMaxNesting) fail("nesting deeper than " + std::to_string(kMaxNesting) + " levels at '" + name + "'");
    switch (v.kind) {
      case Kind::Dict: return flatten_dict(v, name, depth, unwrapped);
      case Kind::Tensor: return add_tensor(name, tensor_from_ref(name, arena().tensors[v.index]));
      case Kind::NdArray: return add_tensor(name, tensor_from_numpy(name, arena().arrays[v.index]));
      case Kind::List:
      case Kind::Tuple: {
        if (auto lit = numeric_literal(v)) return add_tensor(name, tensor_from_literal(name, std::move(*lit)));
        for (size_t i = 0; i < v.items.size(); ++i) flatten_value(*v.items[i], join(name, std::to_string(i)), depth + 1, false);
        return;
      }
      case Kind::None:
      case Kind::Bool:
      case Kind::Int:
      case Kind::Float:
      case Kind::Str: return add_metadata(name, scalar_json(v));
      default: fail("entry '" + name + "' holds a value that is neither a tensor nor plain data");
    }
  }

  static std::string scalar_json(const Value& v) {
    switch (v.kind) {
      case Kind::None: return "null";
      case Kind::Bool: return v.boolean ? "true" : "false";
      case Kind::Int: return std::to_string(v.integer);
      case Kind::Float: return nlohmann::json(v.real).dump();
      default: return nlohmann::json(v.text).dump();
    }
  }

  void add_metadata(const std::string& raw_name, std::string json) {
    const std::string name = claim_name(raw_name);
    ck_.metadata_[name] = std::move(json);
  }

  void add_tensor(const std::string& raw_name, CheckpointTensor t) {
    t.name = claim_name(raw_name);
    ck_.tensors_.push_back(std::move(t));
  }

  // Names must stay unique once `module.` is removed.
  std::string claim_name(const std::string& raw_name) {
    std::string name = strip_module_prefix(raw_name);
    if (name.empty()) fail("an entry has an empty name");
    const auto [it, inserted] = names_.emplace(name, raw_name);
    if (!inserted) fail("entries '" + it->second + "' and '" + raw_name + "' both map to the name '" + name + "'");
    return name;
  }

  CheckpointTensor tensor_from_ref(const std::string& name, const pickle::TensorRef& ref) {
    const pickle::StorageRef& s = arena().storages[ref.storage->index];
    const auto it = storages_.find(s.key);
    if (it == storages_.end() || !it->second.has_data) fail("tensor '" + name + "': storage '" + s.key + "' has no data");
    const size_t esize = dtype_size(s.dtype);
    CheckpointTensor t;
    t.dtype = s.dtype;
    t.shape = ref.sizes;
    t.strides = ref.strides;
    t.offset = ref.offset;
    t.byteswap = byteswap_;
    // The storage value may be a view into the root storage (legacy views).
    t.storage = it->second.bytes.subspan(s.view_offset * esize, s.numel * esize);
    check_extent(name, t, s.numel);
    return t;
  }

  // The highest element index a strided view touches must lie inside its storage.
  void check_extent(const std::string& name, const CheckpointTensor& t, uint64_t storage_numel) {
    uint64_t numel = 1, last = t.offset;
    for (size_t d = 0; d < t.shape.size(); ++d) {
      const auto size = static_cast<uint64_t>(t.shape[d]);
      if (mul_overflows(numel, size, numel)) fail("tensor '" + name + "': element count overflows");
    }
    if (numel == 0) return;
    for (size_t d = 0; d < t.shape.size(); ++d) {
      uint64_t span = 0;
      if (mul_overflows(static_cast<uint64_t>(t.shape[d]) - 1, static_cast<uint64_t>(t.strides[d]), span) ||
          add_overflows(last, span, last))
        fail("tensor '" + name + "': strides overflow");
    }
    if (last >= storage_numel)
      fail("tensor '" + name + "': view (offset " + std::to_string(t.offset) + ", shape/strides) reaches element " +
           std::to_string(last) + " of a storage with " + std::to_string(storage_numel) + " elements");
    uint64_t bytes = 0;
    if (mul_overflows(numel, dtype_size(t.dtype), bytes) || add_overflows(materialized_bytes_, bytes, materialized_bytes_))
      fail("tensor '" + name + "': size overflows");
  }

  // Copying every view out must stay proportional to the file (views may share storage).
  void check_materialize_budget() const {
    const uint64_t budget = std::max<uint64_t>(kMinMaterializeBudget, 4 * static_cast<uint64_t>(data_.size()));
    if (materialized_bytes_ > budget)
      fail("tensors would expand to " + std::to_string(materialized_bytes_) + " bytes, more than " +
           std::to_string(budget) + " allowed for a file of this size (overlapping views?)");
  }

  // Strides of a dense row-major layout (the shape comes from the file: checked for overflow).
  std::vector<int64_t> row_major_strides(const std::string& name, const std::vector<int64_t>& shape) {
    std::vector<int64_t> strides(shape.size(), 1);
    uint64_t stride = 1;
    for (size_t d = shape.size(); d-- > 0;) {
      strides[d] = static_cast<int64_t>(stride);
      if (mul_overflows(stride, static_cast<uint64_t>(std::max<int64_t>(shape[d], 1)), stride) ||
          stride > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
        fail("entry '" + name + "': shape overflows");
    }
    return strides;
  }

  CheckpointTensor tensor_from_bytes(const std::string& name, DType dtype, std::vector<int64_t> shape,
                                     std::span<const std::byte> bytes, bool byteswap) {
    CheckpointTensor t;
    t.dtype = dtype;
    t.shape = std::move(shape);
    t.strides = row_major_strides(name, t.shape);
    t.storage = bytes;
    t.byteswap = byteswap;
    check_extent(name, t, bytes.size() / dtype_size(dtype));
    return t;
  }

  CheckpointTensor tensor_from_numpy(const std::string& name, const pickle::NumpyArray& a) {
    if (!a.built) fail("entry '" + name + "': numpy array without data");
    CheckpointTensor t = tensor_from_bytes(name, a.dtype.dtype, a.shape, std::as_bytes(std::span(a.data)), a.dtype.big_endian);
    if (a.fortran_order) {  // column-major: the first index varies fastest
      std::vector<int64_t> reversed(t.shape.rbegin(), t.shape.rend());
      const auto strides = row_major_strides(name, reversed);
      t.strides.assign(strides.rbegin(), strides.rend());
    }
    return t;
  }

  CheckpointTensor tensor_from_literal(const std::string& name, Literal lit) {
    auto& literals = arena().literals;
    literals.push_back(std::move(lit.bytes));
    const std::string& bytes = literals.back();
    return tensor_from_bytes(name, lit.dtype, std::move(lit.shape), std::as_bytes(std::span(bytes)), false);
  }

  // A rectangular nest of lists/tuples of numbers ([[0.33, 0.33, 0.33]]) becomes a tensor.
  std::optional<Literal> numeric_literal(const Value& v) {
    Literal lit;
    const Value* probe = &v;
    while (probe->kind == Kind::List || probe->kind == Kind::Tuple) {
      if (lit.shape.size() >= pickle::kMaxDims) return std::nullopt;
      lit.shape.push_back(static_cast<int64_t>(probe->items.size()));
      if (probe->items.empty()) break;
      probe = probe->items[0];
    }
    std::vector<const Value*> leaves;
    if (!collect_leaves(v, 0, lit.shape, leaves)) return std::nullopt;
    bool any_float = false;
    for (const Value* leaf : leaves) any_float |= leaf->kind == Kind::Float;
    lit.dtype = any_float || leaves.empty() ? DType::F64 : DType::I64;
    lit.bytes.resize(leaves.size() * 8);
    for (size_t i = 0; i < leaves.size(); ++i) {
      const Value* leaf = leaves[i];
      const int64_t as_int = leaf->kind == Kind::Bool ? leaf->boolean : leaf->integer;
      if (any_float) {
        const double d = leaf->kind == Kind::Float ? leaf->real : static_cast<double>(as_int);
        std::memcpy(lit.bytes.data() + 8 * i, &d, 8);
      } else {
        std::memcpy(lit.bytes.data() + 8 * i, &as_int, 8);
      }
    }
    return lit;
  }

  bool collect_leaves(const Value& v, size_t depth, const std::vector<int64_t>& shape, std::vector<const Value*>& out) {
    visit();
    if (depth == shape.size()) {
      if (v.kind != Kind::Int && v.kind != Kind::Float && v.kind != Kind::Bool) return false;
      out.push_back(&v);
      return true;
    }
    if ((v.kind != Kind::List && v.kind != Kind::Tuple) || static_cast<int64_t>(v.items.size()) != shape[depth]) return false;
    for (const Value* item : v.items)
      if (!collect_leaves(*item, depth + 1, shape, out)) return false;
    return true;
  }

  std::span<const std::byte> data_;
  CheckpointOptions options_;
  Checkpoint ck_;
  std::unordered_map<std::string, StorageInfo> storages_;
  std::unordered_map<std::string, std::string> names_;  // final name -> name in the file
  bool byteswap_ = false;
  size_t visited_ = 0;
  uint64_t materialized_bytes_ = 0;
};

// ---- Checkpoint ---------------------------------------------------------------------------

Checkpoint Checkpoint::open(const std::filesystem::path& path, const CheckpointOptions& options) {
  auto mapping = std::make_shared<MappedFile>(path);
  Checkpoint ck = parse(mapping->bytes(), path.string(), options);
  ck.mapping_ = std::move(mapping);
  return ck;
}

Checkpoint Checkpoint::parse(std::span<const std::byte> data, std::string source_name, const CheckpointOptions& options) {
  return CheckpointBuilder(data, std::move(source_name), options).build();
}

const CheckpointTensor* Checkpoint::find(std::string_view name) const {
  for (const auto& t : tensors_)
    if (t.name == name) return &t;
  return nullptr;
}

int64_t CheckpointTensor::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

bool CheckpointTensor::is_contiguous() const {
  int64_t expected = 1;
  for (size_t d = shape.size(); d-- > 0;) {
    if (shape[d] != 1 && strides[d] != expected) return false;
    expected *= shape[d];
  }
  return true;
}

namespace {
// Copies one element, reversing its bytes when the file is big-endian.
void copy_element(const std::byte* src, std::byte* dst, size_t size, bool swap) {
  if (!swap) {
    std::memcpy(dst, src, size);
    return;
  }
  for (size_t i = 0; i < size; ++i) dst[i] = src[size - 1 - i];
}
}  // namespace

std::vector<std::byte> Checkpoint::contiguous_bytes(const CheckpointTensor& t) const {
  const size_t esize = dtype_size(t.dtype);
  const auto numel = static_cast<size_t>(t.numel());
  std::vector<std::byte> out(numel * esize);
  if (numel == 0) return out;
  if (t.is_contiguous() && !t.byteswap) {
    std::memcpy(out.data(), t.storage.data() + t.offset * esize, out.size());
    return out;
  }
  // Walk the multi-index in row-major order; the extent was checked at parse time.
  std::vector<int64_t> index(t.shape.size(), 0);
  uint64_t src = t.offset;
  for (size_t i = 0; i < numel; ++i) {
    copy_element(t.storage.data() + src * esize, out.data() + i * esize, esize, t.byteswap);
    for (size_t d = t.shape.size(); d-- > 0;) {
      if (++index[d] < t.shape[d]) {
        src += static_cast<uint64_t>(t.strides[d]);
        break;
      }
      src -= static_cast<uint64_t>(t.strides[d]) * static_cast<uint64_t>(t.shape[d] - 1);
      index[d] = 0;
    }
  }
  return out;
}

std::vector<float> Checkpoint::to_float32(const CheckpointTensor& t) const {
  const std::vector<std::byte> bytes = contiguous_bytes(t);
  std::vector<float> out(static_cast<size_t>(t.numel()));
  convert_to_f32(t.dtype, bytes, out);
  return out;
}

bool looks_like_checkpoint(std::span<const std::byte> data) {
  if (looks_like_zip(data)) return true;
  return data.size() >= 4 && static_cast<uint8_t>(data[0]) == 0x80 && static_cast<uint8_t>(data[2]) == 0x8a &&
         static_cast<uint8_t>(data[3]) == 0x0a;
}

std::string strip_module_prefix(std::string_view name) {
  if (name.starts_with(kModulePrefix)) name.remove_prefix(kModulePrefix.size());
  return std::string(name);
}

}  // namespace dytanvo::weights
