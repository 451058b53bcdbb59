# Weight files: safetensors (memory-mapped) and PyTorch checkpoints. No Vulkan here.
add_library(dytanvo_weights STATIC
  dtype.cpp
  safetensors.cpp
)
target_include_directories(dytanvo_weights PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_weights PUBLIC nlohmann_json::nlohmann_json)
