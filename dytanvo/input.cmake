# Host-side input pipeline of `dytanvo run` (no Vulkan): camera intrinsics, frames and their
# preprocessing, the cow mask, mask post-processing, flow/mask outputs.
# Included from dytanvo/CMakeLists.txt.
# GLOBAL: the tests (a sibling directory) link the opencv_* targets through dytanvo_input.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio GLOBAL)
add_library(dytanvo_input STATIC
  ${CMAKE_CURRENT_LIST_DIR}/camera.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cow_mask.cpp
  ${CMAKE_CURRENT_LIST_DIR}/flow_io.cpp
  ${CMAKE_CURRENT_LIST_DIR}/frames.cpp
  ${CMAKE_CURRENT_LIST_DIR}/mask_io.cpp
  ${CMAKE_CURRENT_LIST_DIR}/mask_postprocess.cpp
)
target_include_directories(dytanvo_input PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(dytanvo_input SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(dytanvo_input PUBLIC opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
