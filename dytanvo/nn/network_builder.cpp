#include "dytanvo/nn/network_builder.h"

namespace dytanvo {

rt::Tensor NetworkBuilder::make(rt::Shape shape, const std::string& name, rt::ops::ChannelLayout layout) {
  if (!keep_) return program_.intermediate(shape, name).with_layout(layout);
  rt::Tensor t = program_.persistent(shape, name).with_layout(layout);
  kept_.push_back({name, t});
  return t;
}

rt::Tensor NetworkBuilder::make_nd(const rt::Dims& dims, const std::string& name) {
  if (!keep_) return program_.intermediate_nd(dims, name);
  rt::Tensor t = program_.persistent_nd(dims, name);
  kept_.push_back({name, t});
  return t;
}

void NetworkBuilder::keep(const std::string& name, const rt::Tensor& view, rt::ops::ChannelLayout layout) {
  if (keep_) kept_.push_back({name, view.with_layout(layout)});
}

void NetworkBuilder::conv(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out,
                          rt::ops::Epilogue epilogue, const rt::Tensor* residual,
                          const rt::ops::WinogradLayout& layout) {
  convs_.record(name, x, layer, out, epilogue, residual, layout);
  macs_ += convs_.macs(x.shape(), layer);
}

}  // namespace dytanvo
