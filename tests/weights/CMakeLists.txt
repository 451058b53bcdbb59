# Weight-file tests. The PyTorch checkpoints they read are written at build time by
# make_checkpoints.py (torch.save in both formats); nothing binary is committed.
set(WEIGHTS_FIXTURE_DIR ${CMAKE_CURRENT_BINARY_DIR}/fixtures)
add_custom_command(
  OUTPUT ${WEIGHTS_FIXTURE_DIR}/stamp
  COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/make_checkpoints.py ${WEIGHTS_FIXTURE_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${WEIGHTS_FIXTURE_DIR}/stamp
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/make_checkpoints.py
  COMMENT "Writing PyTorch test checkpoints with ${DYTANVO_PYTHON}"
  VERBATIM)
add_custom_target(weights_fixtures DEPENDS ${WEIGHTS_FIXTURE_DIR}/stamp)

add_executable(weights_tests
  checkpoint_test.cpp
  manifest_test.cpp
  safetensors_test.cpp
  tool_test.cpp
  weight_store_test.cpp
)
target_link_libraries(weights_tests PRIVATE dytanvo_weights dytanvo_manifests GTest::gtest_main)
target_compile_definitions(weights_tests PRIVATE
  WEIGHTS_FIXTURE_DIR="${WEIGHTS_FIXTURE_DIR}"
  WEIGHTS_TOOL_PATH="$<TARGET_FILE:weights_tool>")
add_dependencies(weights_tests weights_fixtures weights_tool)
gtest_discover_tests(weights_tests DISCOVERY_TIMEOUT 60)
