// Read-only memory mapping of a whole file, shared by the readers that hand out views into it.
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>

namespace dytanvo::weights {

class MappedFile {
 public:
  // Throws WeightError naming the file when it cannot be opened or mapped.
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::span<const std::byte> bytes() const { return {static_cast<const std::byte*>(data_), size_}; }

 private:
  void* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace dytanvo::weights
