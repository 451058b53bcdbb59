// SegNet's segmentation head (spec/segnet.md §6.7) against the PyTorch model written from the
// spec (tests/reference/segnet_head_ref.py), fed the reference's scaled cost maps at 576x768
// (head grid 128x170, whose bfmodule_feat halves 170 -> 85 -> 43 -> 22 -> 11), with the random
// weights of the VCN fixture (make_head_fixtures.py). Tolerance: 1e-5 of each tensor's largest
// magnitude, as the VCN's stages.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <map>

#include "dytanvo/nets/seg_head.h"
#include "runtime/weights/safetensors.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

namespace fs = std::filesystem;

constexpr double kRtol = 1e-5;

std::vector<float> fixture_floats(const weights::SafetensorsFile& f, const std::string& name) {
  return f32_tensor(f, name, "head fixture");
}

TEST_F(GpuTest, SegHeadMatchesPyTorch) {
  const fs::path dir = fs::path(NETWORK_FIXTURE_DIR);
  const auto fx = weights::SafetensorsFile::open(dir / "head576" / "head.safetensors");
  const auto store = weights::WeightStore::open(dir / "vcn256" / "segnet-sf.pth");
  const auto* in = fx.find("costs_in");
  const auto* out = fx.find("fgmask");
  ASSERT_TRUE(in && out);
  const int h = int(in->shape[2]), w = int(in->shape[3]), H = int(out->shape[2]), W = int(out->shape[3]);
  rt::Program program(context(), "seg_head_parity");
  SegHead head(program, store, h, w, H, W, true);
  rt::Tensor logits = program.persistent({1, 1, H, W}, "logits");
  head.record(logits);
  std::map<std::string, rt::Tensor> kept;
  for (const auto& k : head.intermediates()) kept[k.name] = k.tensor;
  program.finalize();
  program.write(head.input(), fixture_floats(fx, "costs_in"));
  program.run();
  for (const std::string name : {"costs", "pred2", "fgmask_low"})
    expect_close(program.read(kept.at(name)), fixture_floats(fx, name), kRtol, "head " + name);
  expect_close(program.read(logits), fixture_floats(fx, "fgmask"), kRtol, "head fgmask");
}

}  // namespace
}  // namespace dytanvo::test
