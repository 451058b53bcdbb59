// libFuzzer target for the weight-file readers: every input goes through the checkpoint reader
// (zip + legacy + restricted unpickler), the bare unpickler and the safetensors parser. A
// WeightError is the expected way to refuse input; any other exception, crash, sanitizer report,
// leak or hang is a bug.
#include <cstddef>
#include <cstdint>
#include <span>

#include "runtime/weights/checkpoint.h"
#include "runtime/weights/pickle.h"
#include "runtime/weights/safetensors.h"

namespace w = dytanvo::weights;

namespace {

void fuzz_checkpoint(std::span<const std::byte> data) {
  try {
    const w::Checkpoint ck = w::Checkpoint::parse(data, "fuzz", {.verify_crc = false});
    for (const auto& t : ck.tensors()) (void)ck.to_float32(t);
  } catch (const w::WeightError&) {
  }
}

void fuzz_pickle(std::span<const std::byte> data) {
  try {
    w::pickle::Arena arena;
    (void)w::pickle::unpickle(data, arena, nullptr, "fuzz");
  } catch (const w::WeightError&) {
  }
}

void fuzz_safetensors(std::span<const std::byte> data) {
  try {
    const auto st = w::SafetensorsFile::parse(data, "fuzz");
    for (const auto& t : st.tensors()) {
      std::vector<float> out(static_cast<size_t>(t.numel()));
      w::convert_to_f32(t.dtype, t.bytes, out);
    }
  } catch (const w::WeightError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  const std::span<const std::byte> data(reinterpret_cast<const std::byte*>(bytes), size);
  fuzz_checkpoint(data);
  fuzz_pickle(data);
  fuzz_safetensors(data);
  return 0;
}
