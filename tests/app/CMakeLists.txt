# `dytanvo run` end to end against the PyTorch reference (the network fixtures of tests/networks).
add_test(NAME dytanvo_run_matches_reference
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_run.py $<TARGET_FILE:dytanvo>
                 ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(dytanvo_run_matches_reference PROPERTIES LABELS gpu TIMEOUT 600)
