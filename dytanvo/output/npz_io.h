// NumPy .npz archives of float32 arrays (np.savez's format: an uncompressed zip of .npy files),
// for outputs with several arrays per frame pair (`--save-vcn`).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dytanvo {

struct NpzArray {
  std::string name;  // the key np.load gives it ("flow" is stored as flow.npy)
  std::vector<int64_t> shape;
  const float* data = nullptr;  // C order, shape's element count
};

// Writes `arrays` to `path`; throws InputError naming the file on failure, leaving no partial file.
void write_npz_float32(const std::string& path, const std::vector<NpzArray>& arrays);

}  // namespace dytanvo
