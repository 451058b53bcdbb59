# Trajectory geometry, pose/ground-truth files, the reference evaluator (ATE/RPE/KITTI),
# metrics.json and the trajectory plot (no Vulkan).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(dytanvo_eval STATIC geometry.cpp trajectory_io.cpp evaluation.cpp plot.cpp)
target_include_directories(dytanvo_eval PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(dytanvo_eval SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(dytanvo_eval PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
