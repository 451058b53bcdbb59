// One frame pair as the networks' inputs (pipeline.md §4): both images and the intrinsics layer
// after the reference's transform chain.
#pragma once

#include <vector>

#include "dytanvo/input/camera.h"
#include "dytanvo/input/frames.h"

namespace dytanvo {

// One data-loader item: both images and the intrinsics layer as network input planes.
struct NetworkInputs {
  std::vector<float> img1, img2;  // 3 x H x W each
  std::vector<float> intrinsic;   // 2 x H/4 x W/4
};
NetworkInputs prepare_pair(const FramePair& pair, const Intrinsics& k, NetworkSize size, bool kitti);

}  // namespace dytanvo
