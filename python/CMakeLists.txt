# `import dytanvo`: the Python module over the public API (pybind11 from Debian's pybind11-dev),
# for the Python of DYTANVO_PYTHON. It links the API statically, so it needs no libdytanvo.so.
set(PYTHON_EXECUTABLE ${DYTANVO_PYTHON})
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(dytanvo_python dytanvo_module.cpp)
set_target_properties(dytanvo_python PROPERTIES OUTPUT_NAME dytanvo LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(dytanvo_python PRIVATE dytanvo_api)
install(TARGETS dytanvo_python LIBRARY DESTINATION lib/python3/dist-packages COMPONENT python)
