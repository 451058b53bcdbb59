# Tensor manifests of the released checkpoints (no Vulkan): used by weights_tool and the networks.
# Added by the top-level CMakeLists.txt in weights-only builds, else by dytanvo/CMakeLists.txt.
add_library(dytanvo_manifests STATIC manifests.cpp)
target_include_directories(dytanvo_manifests PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_manifests PUBLIC dytanvo_weights)
