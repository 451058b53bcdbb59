# The `dytanvo` command.
find_package(CLI11 QUIET)
add_executable(dytanvo main.cpp run_command.cpp run_outputs.cpp frame_times.cpp)
target_link_libraries(dytanvo dytanvo_api dytanvo_core dytanvo_input dytanvo_output dytanvo_eval)
