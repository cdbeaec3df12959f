# The installed CMake package: lib/cmake/mvcap/mvcapConfig.cmake (find_package(mvcap)) with the
# targets mvcap::core, mvcap::capture, ... that mvcap_add_library exported.
include(CMakePackageConfigHelpers)
set(MVCAP_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/mvcap)
install(EXPORT mvcapTargets NAMESPACE mvcap:: DESTINATION ${MVCAP_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mvcapConfig.cmake.in
  ${PROJECT_BINARY_DIR}/mvcapConfig.cmake INSTALL_DESTINATION ${MVCAP_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mvcapConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mvcapConfig.cmake ${PROJECT_BINARY_DIR}/mvcapConfigVersion.cmake
  DESTINATION ${MVCAP_INSTALL_CMAKEDIR})
