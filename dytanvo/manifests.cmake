# Tensor manifests of the networks (no Vulkan): used by weights_tool and the networks.
# Included from the top-level CMakeLists.txt (weights-only builds) or dytanvo/CMakeLists.txt.
add_library(dytanvo_manifests STATIC ${CMAKE_CURRENT_LIST_DIR}/manifests.cpp)
target_link_libraries(dytanvo_manifests PUBLIC dytanvo_weights)
