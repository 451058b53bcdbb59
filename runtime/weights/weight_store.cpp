#include "runtime/weights/weight_store.h"

#include <cmath>
#include <cstring>
#include <deque>
#include <unordered_map>
#include <unordered_set>

#include "runtime/weights/checkpoint.h"
#include "runtime/weights/format.h"
#include "runtime/weights/mapped_file.h"
#include "runtime/weights/safetensors.h"

namespace dytanvo::weights {

struct WeightStore::Contents {
  std::string source_name;
  std::vector<WeightEntry> entries;
  std::unordered_map<std::string, size_t> index;
  std::map<std::string, std::string> metadata;
  std::deque<std::vector<float>> converted;  // float32 copies owned by the store
  std::shared_ptr<SafetensorsFile> safetensors;  // keeps the mapping behind zero-copy spans

  void add(std::string name, std::vector<int64_t> shape, DType dtype, std::span<const float> data) {
    if (!index.emplace(name, entries.size()).second)
      throw WeightError(source_name + ": two tensors are named '" + name + "' once 'module.' is removed");
    entries.push_back({std::move(name), std::move(shape), dtype, data});
  }
  std::span<const float> keep(std::vector<float> values) {
    converted.push_back(std::move(values));
    return converted.back();
  }
};

namespace {

void load_safetensors(SafetensorsFile file, WeightStore::Contents& c) {
  c.safetensors = std::make_shared<SafetensorsFile>(std::move(file));
  c.metadata = c.safetensors->metadata();
  for (const TensorInfo& t : c.safetensors->tensors()) {
    const auto numel = static_cast<size_t>(t.numel());
    const bool aligned = reinterpret_cast<uintptr_t>(t.bytes.data()) % alignof(float) == 0;
    if (t.dtype == DType::F32 && aligned) {  // zero copy: read straight from the mapping
      c.add(strip_module_prefix(t.name), t.shape, t.dtype, {reinterpret_cast<const float*>(t.bytes.data()), numel});
      continue;
    }
    std::vector<float> values(numel);
    convert_to_f32(t.dtype, t.bytes, values);
    c.add(strip_module_prefix(t.name), t.shape, t.dtype, c.keep(std::move(values)));
  }
}

void load_checkpoint(const Checkpoint& ck, WeightStore::Contents& c) {
  c.metadata = ck.metadata();
  for (const CheckpointTensor& t : ck.tensors()) c.add(t.name, t.shape, t.dtype, c.keep(ck.to_float32(t)));
}

size_t count_non_finite(std::span<const float> data) {
  size_t n = 0;
  for (float v : data) n += std::isfinite(v) ? 0 : 1;
  return n;
}

}  // namespace

std::string shape_to_string(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ',';
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

int64_t WeightEntry::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

WeightStore WeightStore::open(const std::filesystem::path& path) {
  auto c = std::make_shared<Contents>();
  c->source_name = path.string();
  if (detect_file_format(path) == FileFormat::Safetensors) load_safetensors(SafetensorsFile::open(path), *c);
  else load_checkpoint(Checkpoint::open(path), *c);
  return WeightStore(std::move(c), "");
}

WeightStore WeightStore::parse(std::span<const std::byte> bytes, std::string source_name, bool verify_crc) {
  auto c = std::make_shared<Contents>();
  c->source_name = source_name;
  switch (detect_format(bytes)) {
    case FileFormat::Safetensors: load_safetensors(SafetensorsFile::parse(bytes, std::move(source_name)), *c); break;
    case FileFormat::PyTorchZip:
    case FileFormat::PyTorchLegacy:
      load_checkpoint(Checkpoint::parse(bytes, std::move(source_name), {.verify_crc = verify_crc}), *c);
      break;
    case FileFormat::Unknown: throw WeightError(c->source_name + ": not a PyTorch checkpoint or safetensors file");
  }
  return WeightStore(std::move(c), "");
}

const std::string& WeightStore::source_name() const { return contents_->source_name; }
const std::map<std::string, std::string>& WeightStore::metadata() const { return contents_->metadata; }

std::vector<std::string> WeightStore::names() const {
  std::vector<std::string> out;
  for (const auto& e : contents_->entries)
    if (e.name.starts_with(prefix_)) out.push_back(e.name.substr(prefix_.size()));
  return out;
}

const WeightEntry* WeightStore::find(std::string_view name) const {
  const auto it = contents_->index.find(prefix_ + std::string(name));
  return it == contents_->index.end() ? nullptr : &contents_->entries[it->second];
}

const WeightEntry& WeightStore::at(std::string_view name) const {
  if (const WeightEntry* e = find(name)) return *e;
  throw WeightError(source_name() + ": no tensor '" + prefix_ + std::string(name) + "'");
}

WeightStore WeightStore::prefixed(std::string_view prefix) const { return WeightStore(contents_, prefix_ + std::string(prefix)); }

ManifestReport WeightStore::inspect(const std::vector<ExpectedTensor>& manifest) const {
  ManifestReport r;
  std::unordered_set<std::string> expected;
  for (const ExpectedTensor& m : manifest) {
    expected.insert(m.name);
    const WeightEntry* e = find(m.name);
    if (!e) {
      if (m.required) r.missing.push_back(prefix_ + m.name + " " + shape_to_string(m.shape));
    } else if (e->shape != m.shape) {
      r.wrong_shape.push_back(prefix_ + m.name + " is " + shape_to_string(e->shape) + ", expected " + shape_to_string(m.shape));
    } else if (const size_t bad = m.required ? count_non_finite(e->data) : 0; bad > 0) {
      r.non_finite.push_back(prefix_ + m.name + " has " + std::to_string(bad) + " NaN/Inf values");
    }
  }
  for (const std::string& n : names())
    if (!expected.count(n)) r.unexpected.push_back(prefix_ + n);
  return r;
}

void WeightStore::check(const std::vector<ExpectedTensor>& manifest, std::string_view network_name) const {
  const ManifestReport r = inspect(manifest);
  if (r.ok()) return;
  std::string msg = source_name() + ": cannot run " + std::string(network_name) + " from this file (" +
                    std::to_string(r.problem_count()) + " problems):";
  for (const auto& s : r.missing) msg += "\n  missing: " + s;
  for (const auto& s : r.wrong_shape) msg += "\n  wrong shape: " + s;
  for (const auto& s : r.non_finite) msg += "\n  non-finite: " + s;
  throw WeightError(msg);
}

}  // namespace dytanvo::weights
