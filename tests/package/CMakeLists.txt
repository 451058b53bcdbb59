# The installed package from another project's point of view (examples/track_frames), and the .deb.
add_test(NAME dytanvo_package_example_matches_command
         COMMAND ${DYTANVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_package.py ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:dytanvo> ${CMAKE_BINARY_DIR}/fixtures/networks/n448 ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(dytanvo_package_example_matches_command PROPERTIES LABELS gpu TIMEOUT 900)
