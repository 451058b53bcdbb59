find_package(CLI11 QUIET)

add_library(dytanvo_bench_util STATIC bench_util.cpp cpu_peak.cpp)
# The multiply-then-add peak kernel must stay unfused (see cpu_peak.cpp).
set_source_files_properties(cpu_peak.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_include_directories(dytanvo_bench_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dytanvo_bench_util PUBLIC nlohmann_json::nlohmann_json)
target_compile_definitions(dytanvo_bench_util PRIVATE DYTANVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dytanvo-conv-bench conv2d_bench.cpp)
target_link_libraries(dytanvo-conv-bench dytanvo_runtime dytanvo_bench_util)
target_compile_definitions(dytanvo-conv-bench PRIVATE DYTANVO_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                                                      DYTANVO_PYTHON_PATH="${DYTANVO_PYTHON}")

add_executable(dytanvo-bench dytanvo_bench.cpp network_stage.cpp loop_stage.cpp random_weights.cpp)
target_link_libraries(dytanvo-bench dytanvo_core dytanvo_input dytanvo_bench_util)
target_compile_definitions(dytanvo-bench PRIVATE DYTANVO_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                                                 DYTANVO_PYTHON_PATH="${DYTANVO_PYTHON}")
