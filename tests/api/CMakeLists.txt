# The public API against the network fixtures, on a device of its own and on the test's.
add_executable(api_tests tracker_test.cpp)
target_link_libraries(api_tests dytanvo_api GTest::gtest_main)
target_compile_definitions(api_tests PRIVATE DYTANVO_NETWORK_FIXTURE_DIR="${CMAKE_BINARY_DIR}/fixtures/networks")
add_dependencies(api_tests network_fixtures)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gpu TIMEOUT 600)
