# Weight files: safetensors (memory-mapped) and PyTorch checkpoints. No Vulkan here.
add_library(dytanvo_weights STATIC
  checkpoint.cpp
  dtype.cpp
  format.cpp
  mapped_file.cpp
  pickle.cpp
  safetensors.cpp
  weight_store.cpp
  zip_reader.cpp
)
target_include_directories(dytanvo_weights PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_weights PUBLIC nlohmann_json::nlohmann_json)
