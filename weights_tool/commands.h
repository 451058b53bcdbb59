// The weights_tool subcommands. Each returns the process exit code and writes its report to
// `out`; failures to read a file are thrown as WeightError (main prints them on one line).
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>

namespace dytanvo::weights_tool {

enum ExitCode : int {
  kOk = 0,
  kVerifyFailed = 1,  // the file was read, but the network cannot run from it
  kBadInput = 2,      // missing file, wrong format, corrupt data, write failure
};

struct ConvertOptions {
  bool keep_dtype = false;  // keep F16/F64/BF16 instead of converting floating tensors to F32
  bool force = false;       // replace an existing output (never the input itself)
};
int convert(const std::filesystem::path& in, const std::filesystem::path& out, const ConvertOptions& options, std::ostream& log);

int list(const std::filesystem::path& file, std::ostream& out);

struct VerifyOptions {
  std::string model;
  bool strict = false;       // unexpected tensors fail as well
  bool show_all = false;     // list every unexpected tensor, not the first few
};
int verify(const std::filesystem::path& file, const VerifyOptions& options, std::ostream& out);

std::string sha256_hex(const std::filesystem::path& file);

}  // namespace dytanvo::weights_tool
