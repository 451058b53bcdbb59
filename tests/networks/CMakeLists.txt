# Network parity against the PyTorch models written from the spec (tests/reference), with random
# weights; fixtures are generated at build time. Two sizes: the default 448x640 with no mask, and
# 384x576 with a box mask (fractional edges) so the pose input masking is exercised.
set(NETWORK_FIXTURE_DIR ${CMAKE_BINARY_DIR}/fixtures/networks)
file(GLOB reference_scripts CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/reference/*.py)
set(network_fixture_stamps)
foreach(spec "448x640;0;none;n448" "384x576;1;box;n384")
  list(GET spec 0 size)
  list(GET spec 1 seed)
  list(GET spec 2 mask)
  list(GET spec 3 name)
  add_custom_command(
    OUTPUT ${NETWORK_FIXTURE_DIR}/${name}/fixture.json
    COMMAND ${DYTANVO_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/make_network_fixtures.py
            --out ${NETWORK_FIXTURE_DIR}/${name} --size ${size} --seed ${seed} --init-mask ${mask}
    DEPENDS ${reference_scripts}
    COMMENT "Generating ${size} network fixtures with the PyTorch reference"
    VERBATIM)
  list(APPEND network_fixture_stamps ${NETWORK_FIXTURE_DIR}/${name}/fixture.json)
endforeach()
# MiDaS at a small size (its 105 M random weights are the same at any size).
add_custom_command(
  OUTPUT ${NETWORK_FIXTURE_DIR}/midas128/fixture.json
  COMMAND ${DYTANVO_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/make_midas_fixtures.py
          --out ${NETWORK_FIXTURE_DIR}/midas128 --size 128x160 --seed 0
  DEPENDS ${reference_scripts}
  COMMENT "Generating 128x160 MiDaS fixtures with the PyTorch reference"
  VERBATIM)
list(APPEND network_fixture_stamps ${NETWORK_FIXTURE_DIR}/midas128/fixture.json)
add_custom_target(network_fixtures DEPENDS ${network_fixture_stamps})

add_executable(network_tests network_parity_test.cpp conv_planner_test.cpp batchnorm_fold_test.cpp midas_parity_test.cpp)
target_link_libraries(network_tests dytanvo_core dytanvo_test_support)
target_compile_definitions(network_tests PRIVATE NETWORK_FIXTURE_DIR="${NETWORK_FIXTURE_DIR}")
add_dependencies(network_tests network_fixtures op_fixtures)
gtest_discover_tests(network_tests DISCOVERY_TIMEOUT 120 PROPERTIES LABELS gpu)
