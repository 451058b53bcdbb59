include(${CMAKE_CURRENT_SOURCE_DIR}/manifests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/evaluation.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/input.cmake)
find_package(CLI11 QUIET)

# The DytanVO networks and algorithm, on top of the runtime.
add_library(dytanvo_core STATIC
  layers.cpp
  pwc_net.cpp
  pose_net.cpp
  odometry.cpp
)
target_include_directories(dytanvo_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_core PUBLIC dytanvo_runtime dytanvo_weights dytanvo_manifests)

# The `dytanvo` command.
add_executable(dytanvo app/main.cpp app/run_command.cpp)
target_link_libraries(dytanvo dytanvo_core dytanvo_input dytanvo_eval)
