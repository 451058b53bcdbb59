# The networks, written as their layer tables on top of the network builder.
add_library(dytanvo_nets STATIC pwc_net.cpp pose_net.cpp midas_net.cpp rigidmask_blocks.cpp vcn_net.cpp seg_head.cpp)
target_include_directories(dytanvo_nets PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_nets PUBLIC dytanvo_nn dytanvo_manifests)
