// Tells weight-file formats apart by their first bytes, never by the file name.
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <string>

namespace dytanvo::weights {

enum class FileFormat { Safetensors, PyTorchZip, PyTorchLegacy, Unknown };

FileFormat detect_format(std::span<const std::byte> data);
// Reads the start of `path`; throws WeightError when it cannot be read, or (naming the file and
// the formats expected) when it is empty or in none of the formats.
FileFormat detect_file_format(const std::filesystem::path& path);

}  // namespace dytanvo::weights
