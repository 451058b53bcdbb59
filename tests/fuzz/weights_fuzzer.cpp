// libFuzzer target for the weight-file readers: every input goes through the checkpoint reader
// (zip + legacy + restricted unpickler), the bare unpickler, the safetensors parser, and the
// weight store with what the networks do with a file before they use it: check it against a
// manifest, identify it against every released network's, check the combined file's prefixed
// views, and read SegNet's input means. A WeightError is the expected way to refuse input; any other exception, crash, sanitizer
// report, leak or hang is a bug.
#include <cstddef>
#include <cstdint>
#include <span>

#include "dytanvo/manifests/manifests.h"
#include "runtime/weights/checkpoint.h"
#include "runtime/weights/pickle.h"
#include "runtime/weights/safetensors.h"
#include "runtime/weights/weight_store.h"

namespace w = dytanvo::weights;
namespace m = dytanvo::manifests;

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

template <class F>
void refused_or_done(F&& f) {
  try {
    f();
  } catch (const w::WeightError&) {
  }
}

void fuzz_weight_store(std::span<const std::byte> data) {
  refused_or_done([&] {
    const w::WeightStore store = w::WeightStore::parse(data, "fuzz", /*verify_crc=*/false);
    // check_network identifies the file (every manifest) where it is not the one asked for.
    refused_or_done([&] { m::check_network(store, m::pose(), "VOFlowRes"); });
    refused_or_done([&] { m::check_network(store.prefixed("flowNet."), m::pwc(), "PWC-DC"); });
    refused_or_done([&] { m::check_network(store.prefixed("flowPoseNet."), m::pose(), "VOFlowRes"); });
    for (const char* mean : {"mean_L", "mean_R"}) refused_or_done([&] { (void)m::segnet_input_mean(store, mean); });
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  const std::span<const std::byte> data(reinterpret_cast<const std::byte*>(bytes), size);
  fuzz_checkpoint(data);
  fuzz_pickle(data);
  fuzz_safetensors(data);
  fuzz_weight_store(data);
  return 0;
}
