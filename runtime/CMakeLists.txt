add_subdirectory(weights)

# The Vulkan runtime: knows nothing about DytanVO.
file(GLOB op_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.cpp)
add_library(dytanvo_runtime STATIC
  error.cpp
  context.cpp
  kernel.cpp
  buffer.cpp
  host_memory.cpp
  tensor.cpp
  tuning.cpp
  host_transfer.cpp
  timestamp_queries.cpp
  work_claims.cpp
  arena.cpp
  hazard.cpp
  program.cpp
  ${op_sources}
)
target_include_directories(dytanvo_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_runtime PUBLIC Vulkan::Vulkan dytanvo_shaders Threads::Threads)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(dytanvo_runtime PRIVATE Eigen3::Eigen)  # Eigen::half: fp32 <-> fp16 on upload and download
