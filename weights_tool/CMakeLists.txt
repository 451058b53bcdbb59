# weights_tool: convert / list / verify PyTorch checkpoints and safetensors files.
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
add_executable(weights_tool main.cpp commands.cpp)
target_link_libraries(weights_tool PRIVATE dytanvo_weights dytanvo_manifests CLI11::CLI11 OpenSSL::Crypto)
