#include "support/test_support.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <utility>

namespace dytanvo::test {

rt::ops::Activation fixture_activation(const std::string& name) {
  if (name == "relu") return rt::ops::Activation::ReLU;
  if (name == "leaky") return rt::ops::Activation::LeakyReLU;
  return rt::ops::Activation::None;
}

rt::Context& context() {
  static std::unique_ptr<rt::Context> ctx = [] {
    rt::ContextOptions options;
    options.validation = true;  // tests always run under the validation layer
    return std::make_unique<rt::Context>(options);
  }();
  return *ctx;
}

void GpuTest::SetUp() { messages_before_ = context().validation_messages(); }

void GpuTest::TearDown() {
  EXPECT_EQ(context().validation_messages(), messages_before_) << "the Vulkan validation layer reported messages";
}

std::vector<float> f32_tensor(const weights::SafetensorsFile& file, const std::string& name, const std::string& what) {
  const auto* t = file.find(name);
  if (!t) throw std::runtime_error(what + " has no tensor '" + name + "'");
  if (t->dtype != weights::DType::F32) throw std::runtime_error(what + " tensor '" + name + "' is not F32");
  std::vector<float> out(size_t(t->numel()));
  std::memcpy(out.data(), t->bytes.data(), out.size() * 4);
  return out;
}

std::vector<float> FixtureCase::floats(const std::string& tensor) const {
  return f32_tensor(file, tensor, "fixture " + name);
}

rt::Shape FixtureCase::shape(const std::string& tensor) const {
  const auto* t = file.find(tensor);
  if (!t) throw std::runtime_error("fixture " + name + " has no tensor '" + tensor + "'");
  int dims[4] = {1, 1, 1, 1};
  const size_t rank = t->shape.size();
  if (rank > 4) throw std::runtime_error("fixture tensor '" + tensor + "' has rank > 4");
  for (size_t i = 0; i < rank; ++i) dims[4 - rank + i] = static_cast<int>(t->shape[i]);
  return {dims[0], dims[1], dims[2], dims[3]};
}

rt::Dims FixtureCase::dims(const std::string& tensor) const {
  const auto* t = file.find(tensor);
  if (!t) throw std::runtime_error("fixture " + name + " has no tensor '" + tensor + "'");
  if (t->shape.empty() || t->shape.size() > size_t(rt::kMaxRank))
    throw std::runtime_error("fixture tensor '" + tensor + "' has rank " + std::to_string(t->shape.size()) +
                             ", expected 1 to " + std::to_string(rt::kMaxRank));
  return rt::Dims(t->shape);
}

std::vector<std::string> case_names(const std::string& op) {
  std::ifstream in(std::string(DYTANVO_FIXTURE_DIR) + "/" + op + "/cases.txt");
  std::vector<std::string> names;
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) names.push_back(line);
  if (names.empty()) names.push_back("MISSING_FIXTURES");  // makes the suite fail loudly
  return names;
}

FixtureCase load_case(const std::string& op, const std::string& name) {
  const std::string path = std::string(DYTANVO_FIXTURE_DIR) + "/" + op + "/" + name + ".safetensors";
  FixtureCase c{name, {}, weights::SafetensorsFile::open(path)};
  c.params = nlohmann::json::parse(c.file.metadata().at("params"));
  return c;
}

GuardedOutput guarded_output(rt::Program& program, rt::Shape shape, const std::string& name, int before, int after) {
  GuardedOutput g;
  g.before = before;
  const rt::Shape parent{shape.n, shape.c + before + after, shape.h, shape.w};
  g.block = program.persistent({1, 1, 1, int(parent.numel() + 2 * kGuard)}, name + ".guarded");
  g.parent = rt::Tensor(g.block.slot(), kGuard, parent, uint64_t(parent.c) * parent.plane());
  g.view = g.parent.channels(before, shape.c);
  return g;
}

GuardedOutput guarded_volume(rt::Program& program, const rt::Dims& dims, const std::string& name, int guard) {
  GuardedOutput g;
  g.block = program.persistent({1, 1, 1, int(dims.numel() + 2 * guard)}, name + ".guarded");
  g.parent = rt::Tensor(g.block.slot(), uint64_t(guard), dims, rt::dense_strides(dims));
  g.view = g.parent;
  return g;
}

float sentinel_of(const rt::Program& program) {
  return program.storage() == rt::Element::F16 ? kSentinelF16 : kSentinel;
}

void plant_sentinels(rt::Program& program, const GuardedOutput& out) { program.fill_slot(out.block, sentinel_of(program)); }

std::vector<float> read_checked(rt::Program& program, const GuardedOutput& out) {
  std::vector<float> all = program.read(out.block);
  std::vector<bool> inside(all.size(), false);
  const rt::Tensor& v = out.view;
  const uint64_t base = v.offset_in_slot();
  std::vector<float> values;
  values.reserve(v.dims().numel());
  if (!v.is_nchw()) {  // a dense volume (guarded_volume)
    for (uint64_t i = 0; i < uint64_t(v.dims().numel()); ++i) {
      inside[base + i] = true;
      values.push_back(all[base + i]);
    }
  }
  for (int b = 0; v.is_nchw() && b < v.n(); ++b)
    for (uint64_t i = 0; i < uint64_t(v.c()) * v.shape().plane(); ++i) {
      const uint64_t at = base + uint64_t(b) * v.batch_stride() + i;
      inside[at] = true;
      values.push_back(all[at]);
    }
  size_t clobbered = 0, first = 0;
  const float sentinel = sentinel_of(program);
  for (size_t i = 0; i < all.size(); ++i)
    if (!inside[i] && all[i] != sentinel && clobbered++ == 0) first = i;
  EXPECT_EQ(clobbered, 0u) << clobbered << " elements outside the output view were written (first at element " << first
                           << " of the guarded block, value " << (clobbered ? all[first] : 0.0f) << ")";
  return values;
}

void print_best_time(rt::Program& program, const std::string& label) {
  double best = 1e30;
  for (int i = 0; i < 5; ++i) {
    program.run();
    for (const auto& t : program.timings()) best = std::min(best, t.ms);
  }
  std::cout << "[   TIME   ] " << label << ": " << best << " ms\n";
}

namespace {
// NCHW values to channel quads (to_quads) or back.
std::vector<float> reorder_quads(const std::vector<float>& from, rt::Shape s, bool to_quads) {
  std::vector<float> to(from.size());
  const size_t plane = size_t(s.h) * s.w;
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < s.c; ++c)
      for (size_t i = 0; i < plane; ++i) {
        const size_t planar = (size_t(n) * s.c + c) * plane + i;
        const size_t quad = (size_t(n) * s.c + c / 4 * 4) * plane + i * 4 + c % 4;
        to[to_quads ? quad : planar] = from[to_quads ? planar : quad];
      }
  return to;
}
}  // namespace

std::vector<float> planar_to_quads(const std::vector<float>& planar, rt::Shape s) { return reorder_quads(planar, s, true); }
std::vector<float> quads_to_planar(const std::vector<float>& quads, rt::Shape s) { return reorder_quads(quads, s, false); }

void expect_close(const std::vector<float>& gpu, const std::vector<float>& ref, double rtol, const std::string& what) {
  ASSERT_EQ(gpu.size(), ref.size()) << what;
  double scale = 0;
  for (float r : ref)
    if (std::isfinite(r)) scale = std::max(scale, double(std::fabs(r)));
  const double tol = rtol * std::max(scale, 1e-30);
  size_t bad = 0, worst = 0;
  double worst_err = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    const float g = gpu[i], r = ref[i];
    bool ok;
    if (std::isnan(r) || std::isnan(g)) {
      ok = std::isnan(r) && std::isnan(g);
    } else if (std::isinf(r) || std::isinf(g)) {
      ok = g == r;
    } else {
      const double err = std::fabs(double(g) - double(r));
      ok = err <= tol;
      if (err > worst_err) worst_err = err, worst = i;
    }
    if (!ok && bad++ < 5)
      ADD_FAILURE() << what << ": element " << i << " gpu=" << g << " ref=" << r << " (tolerance " << tol << ")";
  }
  // DYTANVO_TEST_PRINT_ERRORS=1: every comparison's worst error relative to its tolerance's scale,
  // to see how much margin a kernel change leaves (F(6x6,3x3) was judged so).
  if (const char* e = std::getenv("DYTANVO_TEST_PRINT_ERRORS"); e && *e && std::string(e) != "0")
    std::fprintf(stderr, "worst error %-60s %.3g of max|ref| (tolerance %.3g)\n", what.c_str(),
                 worst_err / std::max(scale, 1e-30), rtol);
  EXPECT_EQ(bad, 0u) << what << ": " << bad << " of " << ref.size() << " elements differ; worst abs error " << worst_err
                     << " at " << worst << ", max|ref| " << scale;
}

std::vector<float> read_planar(rt::Program& program, const rt::Tensor& t) {
  const auto v = program.read(t);
  return t.layout() == rt::ops::ChannelLayout::ChannelQuads ? quads_to_planar(v, t.shape()) : v;
}

void write_planar(rt::Program& program, const rt::Tensor& t, const std::vector<float>& planar) {
  program.write(t, t.layout() == rt::ops::ChannelLayout::ChannelQuads ? planar_to_quads(planar, t.shape()) : planar);
}

}  // namespace dytanvo::test
