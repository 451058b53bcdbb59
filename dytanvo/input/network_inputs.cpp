#include "dytanvo/input/network_inputs.h"

namespace dytanvo {

NetworkInputs prepare_pair(const FramePair& pair, const Intrinsics& k, NetworkSize size, bool kitti) {
  const FrameGeometry g = plan_geometry(pair.first.bgr.size(), size, kitti);
  const size_t image_floats = size_t(3) * size.height * size.width;
  NetworkInputs in;
  in.img1.resize(image_floats);
  in.img2.resize(image_floats);
  bgr_to_network_planes(apply_geometry(pair.first.bgr, g), in.img1.data());
  bgr_to_network_planes(apply_geometry(pair.second.bgr, g), in.img2.data());
  const cv::Mat layer = network_intrinsics_layer(k, g);
  in.intrinsic.resize(size_t(2) * layer.rows * layer.cols);
  hwc_to_chw(layer, in.intrinsic.data());
  return in;
}

}  // namespace dytanvo
