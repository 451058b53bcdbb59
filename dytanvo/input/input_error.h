// The error type of the host-side input pipeline (command-line values, frames, calibration,
// output files). Messages name the offending file or option so that they can be shown as-is.
#pragma once

#include <stdexcept>

namespace dytanvo {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dytanvo
