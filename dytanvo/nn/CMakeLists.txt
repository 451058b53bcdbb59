# The network builder: weights by reference key into a program's constants, BatchNorm folded at
# load time, the convolution path per layer (Winograd or direct), named intermediates and MAC
# counts. Uses the runtime's public op headers only.
add_library(dytanvo_nn STATIC conv_planner.cpp layer_weights.cpp network_builder.cpp)
target_include_directories(dytanvo_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dytanvo_nn PUBLIC dytanvo_runtime dytanvo_weights)
