#include "weights_tool/commands.h"

#include <openssl/evp.h>

#include <memory>
#include <ostream>

#include "dytanvo/manifests/manifests.h"
#include "runtime/weights/checkpoint.h"
#include "runtime/weights/format.h"
#include "runtime/weights/mapped_file.h"
#include "runtime/weights/safetensors.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo::weights_tool {

using weights::Checkpoint;
using weights::CheckpointTensor;
using weights::DType;
using weights::WeightError;

namespace {

constexpr size_t kUnexpectedShown = 20;

bool is_checkpoint_file(const std::filesystem::path& file) {
  return weights::detect_file_format(file) != weights::FileFormat::Safetensors;
}

std::string format_name(Checkpoint::Format f) { return f == Checkpoint::Format::Zip ? "pytorch-zip" : "pytorch-legacy"; }

// Tensor bytes as they go into the safetensors file.
struct ConvertedTensor {
  std::string name;
  DType dtype;
  std::vector<int64_t> shape;
  std::vector<std::byte> bytes;
};

ConvertedTensor convert_tensor(const Checkpoint& ck, const CheckpointTensor& t, bool keep_dtype) {
  ConvertedTensor c{t.name, t.dtype, t.shape, {}};
  if (keep_dtype || !weights::is_floating(t.dtype) || t.dtype == DType::F32) {
    c.bytes = ck.contiguous_bytes(t);
    return c;
  }
  const std::vector<float> values = ck.to_float32(t);
  const auto raw = std::as_bytes(std::span(values));
  c.dtype = DType::F32;
  c.bytes.assign(raw.begin(), raw.end());
  return c;
}

void print_tensor_line(std::ostream& out, const std::string& name, DType dtype, const std::vector<int64_t>& shape) {
  int64_t numel = 1;
  for (int64_t d : shape) numel *= d;
  out << name << ' ' << weights::dtype_name(dtype) << ' ' << weights::shape_to_string(shape) << ' ' << numel << '\n';
}

}  // namespace

std::string sha256_hex(const std::filesystem::path& file) {
  const weights::MappedFile mapped(file);
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  const auto bytes = mapped.bytes();
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1 ||
      EVP_DigestUpdate(ctx.get(), bytes.data(), bytes.size()) != 1 || EVP_DigestFinal_ex(ctx.get(), digest, &len) != 1)
    throw WeightError(file.string() + ": SHA-256 computation failed");
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 0xf];
  }
  return hex;
}

namespace {

// The output may not be the input (whatever the spelling), nor an existing file unless forced.
void check_output_path(const std::filesystem::path& in, const std::filesystem::path& out, bool force) {
  std::error_code ec;
  if (std::filesystem::exists(out, ec)) {
    if (std::filesystem::equivalent(in, out, ec))
      throw WeightError(out.string() + ": is the input file itself; give another output path");
    if (!force) throw WeightError(out.string() + ": exists; pass --force to replace it");
    if (std::filesystem::is_directory(out, ec)) throw WeightError(out.string() + ": is a folder, expected a file path");
  }
}

}  // namespace

int convert(const std::filesystem::path& in, const std::filesystem::path& out, const ConvertOptions& options, std::ostream& log) {
  check_output_path(in, out, options.force);
  if (!is_checkpoint_file(in))
    throw WeightError(in.string() + ": is already safetensors; expected a PyTorch checkpoint (.pkl/.pth/.pt)");
  const Checkpoint ck = Checkpoint::open(in);
  std::map<std::string, std::string> metadata = ck.metadata();
  for (const auto& [key, value] : std::map<std::string, std::string>{{"source_file", in.filename().string()},
                                                                      {"source_sha256", sha256_hex(in)},
                                                                      {"source_format", format_name(ck.format())}}) {
    if (!metadata.emplace(key, value).second)
      throw WeightError(in.string() + ": checkpoint entry '" + key + "' clashes with the metadata weights_tool records");
  }
  std::vector<ConvertedTensor> converted;
  for (const auto& t : ck.tensors()) converted.push_back(convert_tensor(ck, t, options.keep_dtype));
  std::vector<weights::TensorToWrite> to_write;
  for (const auto& c : converted) to_write.push_back({c.name, c.dtype, c.shape, c.bytes});
  // Written beside the output and renamed into place: a failure leaves no partial file.
  std::filesystem::path partial = out;
  partial += ".partial";
  try {
    weights::write_safetensors(partial, to_write, metadata);
    std::error_code ec;
    std::filesystem::rename(partial, out, ec);
    if (ec) throw WeightError(out.string() + ": cannot write: " + ec.message());
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(partial, ec);
    throw;
  }
  log << out.string() << ": " << converted.size() << " tensors, " << metadata.size() << " metadata entries\n";
  return kOk;
}

int list(const std::filesystem::path& file, std::ostream& out) {
  if (is_checkpoint_file(file)) {
    const Checkpoint ck = Checkpoint::open(file);
    for (const auto& t : ck.tensors()) print_tensor_line(out, t.name, t.dtype, t.shape);
    return kOk;
  }
  const auto st = weights::SafetensorsFile::open(file);
  for (const auto& t : st.tensors()) print_tensor_line(out, t.name, t.dtype, t.shape);
  return kOk;
}

int verify(const std::filesystem::path& file, const VerifyOptions& options, std::ostream& out) {
  const auto manifest = manifests::by_model_name(options.model);
  if (!manifest) throw WeightError("unknown model '" + options.model + "'");
  const auto store = weights::WeightStore::open(file);
  weights::ManifestReport r = store.inspect(*manifest);
  const size_t all_extra = r.unexpected.size();
  std::erase_if(r.unexpected, [&](const std::string& name) { return manifests::is_ignored_extra(options.model, name); });
  const size_t ignored = all_extra - r.unexpected.size();
  for (const auto& s : r.missing) out << "missing: " << s << '\n';
  for (const auto& s : r.wrong_shape) out << "wrong shape: " << s << '\n';
  for (const auto& s : r.non_finite) out << "non-finite: " << s << '\n';
  const size_t shown = options.show_all ? r.unexpected.size() : std::min(r.unexpected.size(), kUnexpectedShown);
  for (size_t i = 0; i < shown; ++i) out << "unexpected: " << r.unexpected[i] << '\n';
  if (shown < r.unexpected.size()) out << "unexpected: ... and " << r.unexpected.size() - shown << " more (--all lists them)\n";
  const bool ok = r.ok() && (!options.strict || r.unexpected.empty());
  out << file.string() << ": " << (ok ? "OK" : "FAILED") << " for " << options.model << " (" << r.missing.size()
      << " missing, " << r.wrong_shape.size() << " wrong shape, " << r.non_finite.size() << " non-finite, "
      << r.unexpected.size() << " unexpected" << (ignored ? ", " + std::to_string(ignored) + " ignored as the reference does" : "")
      << "; manifest " << manifest->size() << " tensors, "
      << manifests::parameter_count(*manifest) << " parameters)\n";
  return ok ? kOk : kVerifyFailed;
}

}  // namespace dytanvo::weights_tool
