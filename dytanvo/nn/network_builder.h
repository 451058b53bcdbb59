// What every network is built with: its program, the convolution planner, the tensors it keeps
// by name for parity tests, and the multiply-adds of what it records. A network holds one and
// reads like its layer table: load in the constructor, make / conv / keep in record.
#pragma once

#include <string>
#include <vector>

#include "dytanvo/nn/conv_planner.h"
#include "runtime/program.h"

namespace dytanvo {

// A tensor a network exposes by name (its intermediates when kept, for parity tests); the tensor
// carries the order of its elements (rt::Tensor::layout).
struct NamedTensor {
  std::string name;
  rt::Tensor tensor;
};
using NamedTensors = std::vector<NamedTensor>;

class NetworkBuilder {
 public:
  NetworkBuilder(rt::Program& program, bool keep_intermediates)
      : program_(program), keep_(keep_intermediates), convs_(program) {}
  NetworkBuilder(const NetworkBuilder&) = delete;
  NetworkBuilder& operator=(const NetworkBuilder&) = delete;

  rt::Program& program() { return program_; }
  ConvPlanner& convs() { return convs_; }
  bool keeping() const { return keep_; }

  // An activation whose elements come in `layout`: from the arena, or persistent and kept under
  // `name` when keeping intermediates.
  rt::Tensor make(rt::Shape shape, const std::string& name,
                  rt::ops::ChannelLayout layout = rt::ops::ChannelLayout::Planar);
  // The same for a tensor of any rank (a cost volume).
  rt::Tensor make_nd(const rt::Dims& dims, const std::string& name);
  // Exposes a view (e.g. a channel slice of a kept tensor) when keeping intermediates.
  void keep(const std::string& name, const rt::Tensor& view,
            rt::ops::ChannelLayout layout = rt::ops::ChannelLayout::Planar);
  // Records a convolution (ConvPlanner::record) and counts its multiply-adds.
  void conv(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out,
            rt::ops::Epilogue epilogue, const rt::Tensor* residual = nullptr,
            const rt::ops::WinogradLayout& layout = {});
  void count_macs(double macs) { macs_ += macs; }
  // Multiply-adds of everything recorded so far.
  double macs() const { return macs_; }
  const NamedTensors& kept() const { return kept_; }

 private:
  rt::Program& program_;
  bool keep_;
  ConvPlanner convs_;
  NamedTensors kept_;
  double macs_ = 0;
};

}  // namespace dytanvo
