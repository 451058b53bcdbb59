# Host-side input of `dytanvo run` (no Vulkan): camera intrinsics, frames and their preprocessing,
# the cow mask, mask post-processing.
# GLOBAL: the tests (a sibling directory) link the opencv_* targets through dytanvo_input.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d GLOBAL)
add_library(dytanvo_input STATIC camera.cpp captured_stderr.cpp cow_mask.cpp frame_geometry.cpp frames.cpp mask_postprocess.cpp
            network_inputs.cpp segnet_input.cpp)
target_include_directories(dytanvo_input PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(dytanvo_input SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(dytanvo_input PUBLIC opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
# Intrinsics is the public API's type (include/dytanvo/dytanvo.h).
target_include_directories(dytanvo_input PUBLIC ${PROJECT_SOURCE_DIR}/include)
