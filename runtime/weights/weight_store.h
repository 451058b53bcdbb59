// The weights a network reads: one file (safetensors, or a PyTorch .pkl/.pth/.pt checkpoint,
// told apart by content), every tensor exposed as float32 under its state-dict name.
//
//   auto store = WeightStore::open("models/vonet_ft.pkl");
//   auto pwc = store.prefixed("flowNet.");          // "conv1a.0.weight" -> "flowNet.conv1a.0.weight"
//   pwc.check(pwc_manifest(), "PWC-DC");            // one WeightError listing every problem
//   std::span<const float> w = pwc.at("conv1a.0.weight").data;
#pragma once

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

// One row of a network's tensor manifest.
struct ExpectedTensor {
  std::string name;
  std::vector<int64_t> shape;
  bool required = true;  // false: may be absent (present in released files, not read by the network)
};

struct WeightEntry {
  std::string name;                // full name in the file (`module.` removed)
  std::vector<int64_t> shape;
  DType source_dtype = DType::F32; // as stored; `data` is always float32
  std::span<const float> data;     // row-major, valid while any WeightStore sharing the file lives

  int64_t numel() const;
};

// What a manifest check found; `check()` turns a non-empty report into a WeightError.
struct ManifestReport {
  std::vector<std::string> missing;      // "name [shape]"
  std::vector<std::string> wrong_shape;  // "name is [a,b], expected [c,d]"
  std::vector<std::string> non_finite;   // "name has N NaN/Inf values"
  std::vector<std::string> unexpected;   // in the file (under the view's prefix) but not in the manifest
  bool ok() const { return missing.empty() && wrong_shape.empty() && non_finite.empty(); }
  size_t problem_count() const { return missing.size() + wrong_shape.size() + non_finite.size(); }
};

class WeightStore {
 public:
  // Throws WeightError naming the file when it cannot be read.
  static WeightStore open(const std::filesystem::path& path);
  // The same for a file's bytes held in memory, which must outlive the store (safetensors tensors
  // are read in place). `verify_crc` false skips zip entries' CRC-32 (the fuzzer's setting).
  static WeightStore parse(std::span<const std::byte> bytes, std::string source_name, bool verify_crc = true);

  const std::string& source_name() const;
  const std::string& prefix() const { return prefix_; }

  // Names visible through this view (the prefix removed), in file order.
  std::vector<std::string> names() const;
  const WeightEntry* find(std::string_view name) const;
  const WeightEntry& at(std::string_view name) const;  // throws WeightError naming file and tensor
  // safetensors __metadata__, or a checkpoint's non-tensor entries (JSON text).
  const std::map<std::string, std::string>& metadata() const;

  // A view in which `name` means `prefix + name` of this one; shares the loaded data.
  WeightStore prefixed(std::string_view prefix) const;

  ManifestReport inspect(const std::vector<ExpectedTensor>& manifest) const;
  // Throws one WeightError listing all missing, wrongly shaped and non-finite tensors.
  void check(const std::vector<ExpectedTensor>& manifest, std::string_view network_name) const;

  struct Contents;  // loaded data, shared by all views of one file

 private:
  WeightStore(std::shared_ptr<const Contents> contents, std::string prefix)
      : contents_(std::move(contents)), prefix_(std::move(prefix)) {}
  std::shared_ptr<const Contents> contents_;
  std::string prefix_;
};

std::string shape_to_string(const std::vector<int64_t>& shape);  // "[16,3,3,3]"

}  // namespace dytanvo::weights
