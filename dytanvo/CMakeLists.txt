# DytanVO on top of the runtime, one library per folder, each knowing only those below it:
# manifests, nn (the network builder), nets, input, output, eval; here the odometry loop; app.
add_subdirectory(manifests)
add_subdirectory(nn)
add_subdirectory(nets)
add_subdirectory(input)
add_subdirectory(output)
add_subdirectory(eval)

# Odometry: the frame-pair algorithm across the networks.
# Depth: MiDaS on a raw frame as the segmentation network prepares it; VCN: SegNet's forward_VCN
# on a raw frame pair.
# SegNetStage: the segmentation network between the pose passes (segnet_geometry: its per-pass
# camera geometry, on the host; rigidity_maps: its cost maps and mask post-processing).
add_library(dytanvo_core STATIC odometry.cpp depth.cpp vcn.cpp segnet_geometry.cpp segnet_stage.cpp
            rigidity_maps.cpp)
target_include_directories(dytanvo_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_core PUBLIC dytanvo_nets dytanvo_input dytanvo_eval opencv_calib3d)

add_subdirectory(api)
add_subdirectory(app)
