# `cmake --install` puts the command, weights_tool, libdytanvo.so, its header and its CMake
# package (DytanVOConfig.cmake); `cpack` in the build folder makes a .deb of the same.
install(TARGETS dytanvo weights_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT command)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME dytanvo-vulkan)
set(CPACK_PACKAGE_VENDOR "DytanVO on Vulkan")
set(CPACK_PACKAGE_CONTACT "DytanVO on Vulkan developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "DytanVO visual odometry for dynamic scenes on Vulkan: the dytanvo command, libdytanvo and its CMake package")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # Depends: from the linked libraries (libvulkan1, OpenCV, ...)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
include(CPack)
