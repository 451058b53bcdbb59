find_package(GTest REQUIRED)
include(GoogleTest)

# Fixtures are made at build time by PyTorch (Debian's python3-torch); nothing binary is committed.
set(DYTANVO_FIXTURE_DIR ${CMAKE_BINARY_DIR}/fixtures/ops)
file(GLOB op_fixture_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.py ${CMAKE_CURRENT_SOURCE_DIR}/support/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/reference/safetensors_io.py)
add_custom_command(
  OUTPUT ${DYTANVO_FIXTURE_DIR}/stamp
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${DYTANVO_FIXTURE_DIR}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DYTANVO_FIXTURE_DIR}
  COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/ops/make_op_fixtures.py ${DYTANVO_FIXTURE_DIR}
  DEPENDS ${op_fixture_scripts}
  COMMENT "Generating op fixtures with PyTorch"
  VERBATIM)
add_custom_target(op_fixtures DEPENDS ${DYTANVO_FIXTURE_DIR}/stamp)

add_library(dytanvo_test_support STATIC support/test_support.cpp support/op_check.cpp support/gtest_main.cpp)
target_include_directories(dytanvo_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dytanvo_test_support PUBLIC dytanvo_runtime dytanvo_weights GTest::gtest)
target_compile_definitions(dytanvo_test_support PUBLIC DYTANVO_FIXTURE_DIR="${DYTANVO_FIXTURE_DIR}")

# Unit tests of the device-free pieces (arena planner, hazard tracker).
add_executable(runtime_unit_tests runtime/arena_test.cpp runtime/hazard_test.cpp runtime/host_memory_test.cpp)
target_link_libraries(runtime_unit_tests dytanvo_runtime GTest::gtest_main)
gtest_discover_tests(runtime_unit_tests DISCOVERY_TIMEOUT 60)

# Every op against PyTorch, on the chosen Vulkan device with validation on.
file(GLOB op_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ops/*_test.cpp ${CMAKE_CURRENT_SOURCE_DIR}/runtime/*_gpu_test.cpp)
add_executable(op_tests ${op_test_sources})
target_link_libraries(op_tests dytanvo_test_support)
add_dependencies(op_tests op_fixtures)
gtest_discover_tests(op_tests DISCOVERY_TIMEOUT 120 PROPERTIES LABELS gpu)
# conv2d chooses 1 or 4 blocks of 8 output channels per invocation by output count; every
# conv2d and Winograd fixture once more with 1 and with 2 forced, so every shape meets one block
# and several, with blocks past the last output channel.
foreach(blocks 1 2)
  add_test(NAME conv2d_fixtures_with_${blocks}_output_blocks
           COMMAND op_tests --gtest_filter=*Conv2d*:*Winograd*)
  set_tests_properties(conv2d_fixtures_with_${blocks}_output_blocks PROPERTIES
                       ENVIRONMENT "DYTANVO_CONV_OB=${blocks}" LABELS gpu TIMEOUT 600)
endforeach()
# On CPU drivers conv2d runs its conv2d_shuffle variant (weights spread by subgroup shuffles); the
# plain variant, which devices without subgroup shuffles get, on every fixture once more.
add_test(NAME conv2d_fixtures_without_subgroup_shuffles COMMAND op_tests --gtest_filter=*Conv2d*:*Winograd*)
set_tests_properties(conv2d_fixtures_without_subgroup_shuffles PROPERTIES
                     ENVIRONMENT "DYTANVO_CONV_SHUFFLE=0" LABELS gpu TIMEOUT 600)

# On CPU drivers the Winograd transform positions are interleaved in sets of 4; every Winograd
# fixture once more with sets of 1 (the layout GPUs get) and of 2.
foreach(set 1 2)
  add_test(NAME winograd_fixtures_with_positions_in_sets_of_${set} COMMAND op_tests --gtest_filter=*Winograd*)
  set_tests_properties(winograd_fixtures_with_positions_in_sets_of_${set} PROPERTIES
                       ENVIRONMENT "DYTANVO_WINOGRAD_INTERLEAVE=${set}" LABELS gpu TIMEOUT 600)
endforeach()

# A Vulkan layer that gives lavapipe a small memory heap or loses the device on cue, so that the
# command's handling of faults real devices have is tested (tests/app/check_faults.py).
add_library(dytanvo_fault_layer MODULE support/fault_layer.cpp)
set_target_properties(dytanvo_fault_layer PROPERTIES OUTPUT_NAME VkLayer_dytanvo_fault CXX_VISIBILITY_PRESET hidden)
set(DYTANVO_FAULT_LAYER_DIR ${CMAKE_BINARY_DIR}/fault_layer)
file(GENERATE OUTPUT ${DYTANVO_FAULT_LAYER_DIR}/VkLayer_dytanvo_fault.json CONTENT
"{\"file_format_version\": \"1.1.2\", \"layer\": {\"name\": \"VK_LAYER_DYTANVO_fault_injection\", \"type\": \"GLOBAL\",
 \"library_path\": \"$<TARGET_FILE:dytanvo_fault_layer>\", \"api_version\": \"1.3.239\", \"implementation_version\": \"1\",
 \"description\": \"DytanVO tests: a small memory heap, a lost device\"}}
")

add_subdirectory(weights)
add_subdirectory(networks)
add_subdirectory(app)
add_subdirectory(eval)
add_subdirectory(input)
add_subdirectory(package)
add_subdirectory(api)
if(DYTANVO_BUILD_PYTHON)
  add_subdirectory(python)
endif()
