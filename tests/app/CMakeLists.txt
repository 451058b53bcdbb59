# `dytanvo run` end to end against the PyTorch reference (the network fixtures of tests/networks).
add_test(NAME dytanvo_run_matches_reference
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_run.py $<TARGET_FILE:dytanvo>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(dytanvo_run_matches_reference PROPERTIES LABELS gpu TIMEOUT 600)

# `dytanvo-bench --peers --rounds` at a small size with validation on: runs, and reports each
# round's speedups and their median (times are never asserted).
add_test(NAME dytanvo_bench_rounds_smoke
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_bench.py $<TARGET_FILE:dytanvo-bench>
                 ${CMAKE_CURRENT_BINARY_DIR}/bench_work)
set_tests_properties(dytanvo_bench_rounds_smoke PROPERTIES LABELS gpu TIMEOUT 600)

# `dytanvo-conv-bench --versus` / `--versus-env` on a small layer with validation on.
add_test(NAME dytanvo_conv_bench_versus_smoke
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_conv_bench.py $<TARGET_FILE:dytanvo-conv-bench>
                 ${CMAKE_CURRENT_BINARY_DIR}/conv_bench_work)
set_tests_properties(dytanvo_conv_bench_versus_smoke PROPERTIES LABELS gpu TIMEOUT 600)

# `dytanvo run --save-depth` (MiDaS at 448x576 on the n448 frames) against the PyTorch reference.
add_test(NAME dytanvo_run_depth_matches_reference
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_depth.py $<TARGET_FILE:dytanvo>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${CMAKE_BINARY_DIR}/fixtures/networks/midas128
                 ${CMAKE_CURRENT_BINARY_DIR}/depth_work)
set_tests_properties(dytanvo_run_depth_matches_reference PROPERTIES LABELS gpu TIMEOUT 900)

# `dytanvo run --save-vcn` (SegNet's forward_VCN at 576x768 on the n448 frames) against the
# PyTorch reference, with the random weights of the VCN fixture.
add_test(NAME dytanvo_run_vcn_matches_reference
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_vcn.py $<TARGET_FILE:dytanvo> $<TARGET_FILE:weights_tool>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${CMAKE_BINARY_DIR}/fixtures/networks/vcn256
                 ${CMAKE_CURRENT_BINARY_DIR}/vcn_work)
set_tests_properties(dytanvo_run_vcn_matches_reference PROPERTIES LABELS gpu TIMEOUT 900)

# DytanVO's refinement loop, `dytanvo run --iterations 2 and 3` with all four networks (segmentation
# at 576x768 on the n448 frames), against the PyTorch pipeline with the fixtures' random weights.
add_test(NAME dytanvo_run_loop_matches_reference
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_loop.py $<TARGET_FILE:dytanvo>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${CMAKE_BINARY_DIR}/fixtures/networks/vcn256
                 ${CMAKE_BINARY_DIR}/fixtures/networks/midas128 ${CMAKE_CURRENT_BINARY_DIR}/loop_work)
set_tests_properties(dytanvo_run_loop_matches_reference PROPERTIES LABELS gpu TIMEOUT 900)

# The PyTorch loop reference itself (tests/reference/dytanvo_ref.py): one pass reproduces the n448
# fixture bit for bit; two and three passes are consistent (no device involved).
add_test(NAME dytanvo_loop_reference_selfcheck
         COMMAND ${DYTANVO_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/test_dytanvo_ref.py ${CMAKE_BINARY_DIR}/fixtures/networks)
set_tests_properties(dytanvo_loop_reference_selfcheck PROPERTIES TIMEOUT 600)

# 500 frame pairs: resident and device memory flat after warm-up, motions equal to two half runs.
add_test(NAME dytanvo_run_soak_500_pairs
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_soak.py $<TARGET_FILE:dytanvo>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${DYTANVO_FAULT_LAYER_DIR} ${CMAKE_CURRENT_BINARY_DIR}/soak_work)
set_tests_properties(dytanvo_run_soak_500_pairs PROPERTIES LABELS gpu TIMEOUT 1500)

# A device out of memory and a lost device (the test layer of tests/support/fault_layer.cpp):
# clear messages, exit 1, the pairs done kept; a healthy run allocates nothing after its first pair.
add_test(NAME dytanvo_run_device_faults
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_faults.py $<TARGET_FILE:dytanvo>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${DYTANVO_FAULT_LAYER_DIR} ${CMAKE_CURRENT_BINARY_DIR}/faults_work)
set_tests_properties(dytanvo_run_device_faults PROPERTIES LABELS gpu TIMEOUT 600)
