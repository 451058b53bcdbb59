#include "runtime/weights/format.h"

#include "runtime/weights/checkpoint.h"
#include "runtime/weights/dtype.h"
#include "runtime/weights/mapped_file.h"
#include "runtime/weights/zip_reader.h"

namespace dytanvo::weights {

FileFormat detect_format(std::span<const std::byte> data) {
  if (looks_like_zip(data)) return FileFormat::PyTorchZip;
  if (looks_like_checkpoint(data)) return FileFormat::PyTorchLegacy;
  // safetensors: 8-byte little-endian header length that fits the file, then a JSON object.
  if (data.size() >= 10 && static_cast<char>(data[8]) == '{') {
    uint64_t len = 0;
    for (int i = 7; i >= 0; --i) len = (len << 8) | static_cast<uint8_t>(data[static_cast<size_t>(i)]);
    if (len >= 2 && len <= data.size() - 8) return FileFormat::Safetensors;
  }
  return FileFormat::Unknown;
}

FileFormat detect_file_format(const std::filesystem::path& path) {
  const MappedFile file(path);
  if (file.bytes().empty()) throw WeightError(path.string() + ": file is empty");
  const FileFormat f = detect_format(file.bytes());
  if (f == FileFormat::Unknown)
    throw WeightError(path.string() +
                      ": unknown weight file format: expected a PyTorch checkpoint (torch.save zip archive or legacy "
                      "pickle) or safetensors (8-byte header length + JSON header)");
  return f;
}

}  // namespace dytanvo::weights
