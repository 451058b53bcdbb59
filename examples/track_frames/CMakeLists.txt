# An application built against the installed DytanVO package:
#   cmake -S examples/track_frames -B build-example -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.16)
project(track_frames LANGUAGES CXX)

find_package(DytanVO 0.1 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)  # the example's own image reading

add_executable(track_frames track_frames.cpp)
set_target_properties(track_frames PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(track_frames PRIVATE DytanVO::dytanvo opencv_core opencv_imgcodecs)
