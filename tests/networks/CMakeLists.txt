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
# One fixture directory `name` made by the reference script `script` with `ARGN`.
function(add_reference_fixture name script comment)
  add_custom_command(
    OUTPUT ${NETWORK_FIXTURE_DIR}/${name}/fixture.json
    COMMAND ${DYTANVO_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/${script} --out ${NETWORK_FIXTURE_DIR}/${name} ${ARGN}
    DEPENDS ${reference_scripts}
    COMMENT "Generating ${comment} with the PyTorch reference"
    VERBATIM)
  set(network_fixture_stamps ${network_fixture_stamps} ${NETWORK_FIXTURE_DIR}/${name}/fixture.json PARENT_SCOPE)
endfunction()
# MiDaS at a small size (its 105 M random weights are the same at any size).
add_reference_fixture(midas128 make_midas_fixtures.py "128x160 MiDaS fixtures" --size 128x160 --seed 0)
# SegNet's forward_VCN at 256x320 (the smallest size at which the reference's own code runs), and
# a free run at the default 576x768 (same weights).
add_reference_fixture(vcn256 make_vcn_fixtures.py "256x320 SegNet VCN fixtures" --size 256x320 --seed 0)
add_reference_fixture(vcn576 make_vcn_fixtures.py "a 576x768 SegNet VCN run" --size 576x768 --seed 0 --outputs-only)
# The KITTI variant (one depth-change output, dc_unc zero), free-running at 256x320.
add_reference_fixture(vcn256kitti make_vcn_fixtures.py "a 256x320 SegNet VCN run, KITTI variant" --size 256x320 --seed 1
                      --variant kitti --outputs-only)
# SegNet's segmentation head at 576x768 (grid 128x170) on the reference's cost maps.
add_reference_fixture(head576 make_head_fixtures.py "576x768 SegNet head fixtures" --size 576x768 --seed 0)
add_custom_target(network_fixtures DEPENDS ${network_fixture_stamps})

add_executable(network_tests network_parity_test.cpp conv_planner_test.cpp batchnorm_fold_test.cpp midas_parity_test.cpp vcn_parity_test.cpp
               seg_head_parity_test.cpp seg_costs_parity_test.cpp)
target_link_libraries(network_tests dytanvo_core dytanvo_test_support nlohmann_json::nlohmann_json)
target_compile_definitions(network_tests PRIVATE NETWORK_FIXTURE_DIR="${NETWORK_FIXTURE_DIR}")
add_dependencies(network_tests network_fixtures op_fixtures)
gtest_discover_tests(network_tests DISCOVERY_TIMEOUT 120 PROPERTIES LABELS gpu)
