include(${CMAKE_CURRENT_SOURCE_DIR}/manifests.cmake)

# The DytanVO networks and algorithm, on top of the runtime.
add_library(dytanvo_core STATIC
  layers.cpp
  pwc_net.cpp
  pose_net.cpp
  odometry.cpp
)
target_include_directories(dytanvo_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_core PUBLIC dytanvo_runtime dytanvo_weights dytanvo_manifests)
