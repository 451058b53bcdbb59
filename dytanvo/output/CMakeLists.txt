# Per-pair outputs of `dytanvo run` (no Vulkan): flow and depth as .npy and colour PNGs, mask PNGs,
# the VCN stage as .npz.
# npz archives (--save-vcn) are uncompressed zips; zlib gives their CRC-32.
find_package(ZLIB REQUIRED)
add_library(dytanvo_output STATIC depth_io.cpp flow_io.cpp mask_io.cpp npz_io.cpp)
target_include_directories(dytanvo_output PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_output PUBLIC dytanvo_input PRIVATE ZLIB::ZLIB)
