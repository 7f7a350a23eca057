# Install rules of the C++ library: the public headers (include/quadgnc), the
# layer static libraries and the umbrella target, exported as the CMake
# package `quadgnc`:
#
#   find_package(quadgnc REQUIRED)
#   target_link_libraries(app PRIVATE quadgnc::quadgnc)   # or one layer: quadgnc::flight
#
# Everything here is the component `Development`; the command-line program is
# `Runtime` (apps/quadgnc).
include(CMakePackageConfigHelpers)

set(QUADGNC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/quadgnc)
get_property(quadgnc_layer_targets GLOBAL PROPERTY QUADGNC_LAYER_TARGETS)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/quadgnc
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        COMPONENT Development
        FILES_MATCHING PATTERN "*.hpp")
install(TARGETS quadgnc ${quadgnc_layer_targets}
        EXPORT quadgncTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT Development)
install(EXPORT quadgncTargets
        NAMESPACE quadgnc::
        DESTINATION ${QUADGNC_INSTALL_CMAKEDIR}
        COMPONENT Development)

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/quadgncConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/quadgncConfig.cmake
                              INSTALL_DESTINATION ${QUADGNC_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the interface.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/quadgncConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION}
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/quadgncConfig.cmake
              ${PROJECT_BINARY_DIR}/quadgncConfigVersion.cmake
        DESTINATION ${QUADGNC_INSTALL_CMAKEDIR}
        COMPONENT Development)
