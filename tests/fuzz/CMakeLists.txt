# libFuzzer targets (clang only). Configure a separate build, e.g. via scripts/fuzz.sh:
#   cmake -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DDYTANVO_WEIGHTS_ONLY=ON -DDYTANVO_BUILD_FUZZERS=ON
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DYTANVO_BUILD_FUZZERS needs clang: configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()

set(DYTANVO_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
# The library under test gets coverage instrumentation and sanitizers as well.
target_compile_options(dytanvo_weights PRIVATE -fsanitize=fuzzer-no-link ${DYTANVO_FUZZ_FLAGS})
target_compile_options(dytanvo_manifests PRIVATE -fsanitize=fuzzer-no-link ${DYTANVO_FUZZ_FLAGS})

add_executable(weights_fuzzer weights_fuzzer.cpp)
target_compile_options(weights_fuzzer PRIVATE -fsanitize=fuzzer ${DYTANVO_FUZZ_FLAGS})
target_link_options(weights_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(weights_fuzzer PRIVATE dytanvo_weights dytanvo_manifests)
