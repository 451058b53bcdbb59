# The public API (include/dytanvo/dytanvo.h), compiled once: linked statically into the command
# and the Python module (which also reach the internals), and as the installed libdytanvo.so,
# which exports the public API only (its own and its static dependencies' other symbols hidden).
add_library(dytanvo_api_objects OBJECT tracker.cpp)
set_target_properties(dytanvo_api_objects PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(dytanvo_api_objects PUBLIC dytanvo_core dytanvo_output)

add_library(dytanvo_api STATIC $<TARGET_OBJECTS:dytanvo_api_objects>)
target_link_libraries(dytanvo_api PUBLIC dytanvo_core dytanvo_output)

add_library(dytanvo_shared SHARED $<TARGET_OBJECTS:dytanvo_api_objects>)
add_library(DytanVO::dytanvo ALIAS dytanvo_shared)
set_target_properties(dytanvo_shared PROPERTIES OUTPUT_NAME dytanvo EXPORT_NAME dytanvo
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
target_link_libraries(dytanvo_shared PRIVATE dytanvo_core dytanvo_output)
target_link_options(dytanvo_shared PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
target_include_directories(dytanvo_shared INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(dytanvo_shared INTERFACE cxx_std_17)

install(TARGETS dytanvo_shared EXPORT DytanVOTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT library NAMELINK_COMPONENT development
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/include/dytanvo/dytanvo.h ${PROJECT_SOURCE_DIR}/include/dytanvo/vulkan.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dytanvo
        COMPONENT development)
set(package_dir ${CMAKE_INSTALL_LIBDIR}/cmake/DytanVO)
install(EXPORT DytanVOTargets NAMESPACE DytanVO:: DESTINATION ${package_dir} COMPONENT development)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/DytanVOConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/DytanVOConfig.cmake INSTALL_DESTINATION ${package_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/DytanVOConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/DytanVOConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/DytanVOConfigVersion.cmake
        DESTINATION ${package_dir} COMPONENT development)
