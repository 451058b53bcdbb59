# `import dytanvo` against the command's outputs on the network fixtures.
add_test(NAME dytanvo_python_module_matches_command
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_module.py $<TARGET_FILE_DIR:dytanvo_python>
                 $<TARGET_FILE:dytanvo> ${CMAKE_BINARY_DIR}/fixtures/networks/n448
                 ${CMAKE_BINARY_DIR}/fixtures/networks/vcn256 ${CMAKE_BINARY_DIR}/fixtures/networks/midas128
                 ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(dytanvo_python_module_matches_command PROPERTIES LABELS gpu TIMEOUT 900)
