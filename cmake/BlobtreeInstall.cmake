include(CMakePackageConfigHelpers)
set(BLOBTREE_CMAKE_DIR lib/cmake/blobtree)
install(EXPORT blobtreeTargets NAMESPACE blobtree:: DESTINATION ${BLOBTREE_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/blobtreeConfig.cmake.in
    ${PROJECT_BINARY_DIR}/blobtreeConfig.cmake INSTALL_DESTINATION ${BLOBTREE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/blobtreeConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/blobtreeConfig.cmake
              ${PROJECT_BINARY_DIR}/blobtreeConfigVersion.cmake
        DESTINATION ${BLOBTREE_CMAKE_DIR})
