// Shared helpers of the weight-file tests.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace dytanvo::weights::test {

inline std::filesystem::path fixture(const std::string& name) { return std::filesystem::path(WEIGHTS_FIXTURE_DIR) / name; }

inline std::string stem_of(const std::string& file) { return std::filesystem::path(file).stem().string(); }

inline std::vector<std::byte> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<char> chars((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> out(chars.size());
  for (size_t i = 0; i < chars.size(); ++i) out[i] = static_cast<std::byte>(chars[i]);
  return out;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline void write_bytes(const std::filesystem::path& p, const std::vector<std::byte>& data) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size()));
}

// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() / ("dytanvo_weights_" + name);
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// The checkpoints written by make_checkpoints.py with expected contents, both formats.
inline const std::vector<std::string>& valid_checkpoints() {
  static const std::vector<std::string> files{"small_zip.pt",   "small_legacy.pkl",  "module_zip.pt", "module_legacy.pkl",
                                              "nested_zip.pt",  "nested_legacy.pkl", "zoo_zip.pt",    "zoo_legacy.pkl",
                                              "zip64_zip.pt",   "big_endian_zip.pt"};
  return files;
}
inline std::filesystem::path expected_for(const std::string& file) { return fixture(stem_of(file) + ".expected.safetensors"); }

}  // namespace dytanvo::weights::test
