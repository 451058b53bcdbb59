# Per-pair outputs of `dytanvo run` (no Vulkan): flow as .npy and colour PNG, mask PNGs.
add_library(dytanvo_output STATIC flow_io.cpp mask_io.cpp)
target_include_directories(dytanvo_output PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_output PUBLIC dytanvo_input)
