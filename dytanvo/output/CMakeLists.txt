# Per-pair outputs of `dytanvo run` (no Vulkan): flow and depth as .npy and colour PNGs, mask PNGs.
add_library(dytanvo_output STATIC depth_io.cpp flow_io.cpp mask_io.cpp)
target_include_directories(dytanvo_output PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_output PUBLIC dytanvo_input)
