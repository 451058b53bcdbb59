# Evaluation, geometry, trajectory files and plot (no GPU). Expected values come from an
# independent NumPy implementation of the spec (eval_ref.py), run at build time.
find_package(GTest REQUIRED)
include(GoogleTest)

set(EVAL_FIXTURE_DIR ${CMAKE_CURRENT_BINARY_DIR}/fixtures)
add_custom_command(
  OUTPUT ${EVAL_FIXTURE_DIR}/expected.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${EVAL_FIXTURE_DIR}
  COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/eval_ref.py ${EVAL_FIXTURE_DIR}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval_ref.py
  COMMENT "Computing evaluation reference values with NumPy"
  VERBATIM)
add_custom_target(eval_fixtures DEPENDS ${EVAL_FIXTURE_DIR}/expected.json)

add_executable(eval_tests
  evaluation_test.cpp
  geometry_test.cpp
  plot_test.cpp
  trajectory_io_test.cpp
)
target_link_libraries(eval_tests PRIVATE dytanvo_eval GTest::gmock GTest::gtest_main)
target_compile_definitions(eval_tests PRIVATE EVAL_FIXTURE_DIR="${EVAL_FIXTURE_DIR}")
add_dependencies(eval_tests eval_fixtures)
gtest_discover_tests(eval_tests DISCOVERY_TIMEOUT 60)
