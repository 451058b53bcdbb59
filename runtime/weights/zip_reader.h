// Reader for the zip container of torch.save (torch >= 1.6): only STORED entries, zip64 aware.
// The archive is untrusted: every offset and size is checked against the buffer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace dytanvo::weights {

struct ZipEntry {
  std::string name;
  std::span<const std::byte> data;  // points into the archive buffer
  uint32_t crc32 = 0;               // as recorded in the central directory
};

class ZipArchive {
 public:
  // Throws WeightError naming `source` for anything malformed, encrypted or compressed.
  static ZipArchive parse(std::span<const std::byte> data, const std::string& source);

  const std::vector<ZipEntry>& entries() const { return entries_; }
  const ZipEntry* find(std::string_view name) const;

 private:
  std::vector<ZipEntry> entries_;
  std::unordered_map<std::string, size_t> index_;  // name -> position in entries_
};

uint32_t crc32(std::span<const std::byte> data);

bool looks_like_zip(std::span<const std::byte> data);

}  // namespace dytanvo::weights
