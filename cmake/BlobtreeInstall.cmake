include(CMakePackageConfigHelpers)
set(BLOBTREE_CMAKE_DIR lib/cmake/blobtree)
install(EXPORT blobtreeTargets NAMESPACE blobtree:: DESTINATION ${BLOBTREE_CMAKE_DIR})
# Dependencies of the optional adapters, for the exported config. OpenVDB's find module is
# looked up when the config is loaded (BlobtreeOpenVDBModule.cmake, installed beside it), not
# taken from the build machine.
set(BLOBTREE_EXTRA_DEPENDENCIES "")
if(TARGET blobtree_vdb)
    string(APPEND BLOBTREE_EXTRA_DEPENDENCIES
        "include(\"\${CMAKE_CURRENT_LIST_DIR}/BlobtreeOpenVDBModule.cmake\")\n"
        "if(NOT BLOBTREE_OPENVDB_MODULE_DIR)\n"
        "    set(blobtree_FOUND FALSE)\n"
        "    set(blobtree_NOT_FOUND_MESSAGE \"blobtree::vdb needs OpenVDB, but its "
        "FindOpenVDB.cmake was not found: set BLOBTREE_OPENVDB_MODULE_DIR to its directory, or "
        "OpenVDB_ROOT\")\n"
        "    return()\n"
        "endif()\n"
        "set(_blobtree_shared \${BUILD_SHARED_LIBS})\n"
        "find_dependency(OpenVDB)\n"
        "set(BUILD_SHARED_LIBS \${_blobtree_shared})\n")
    install(FILES ${PROJECT_SOURCE_DIR}/cmake/BlobtreeOpenVDBModule.cmake
            DESTINATION ${BLOBTREE_CMAKE_DIR})
endif()
if(TARGET blobtree_openmesh)
    string(APPEND BLOBTREE_EXTRA_DEPENDENCIES "find_dependency(OpenMesh)\n")
endif()
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/blobtreeConfig.cmake.in
    ${PROJECT_BINARY_DIR}/blobtreeConfig.cmake INSTALL_DESTINATION ${BLOBTREE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/blobtreeConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/blobtreeConfig.cmake
              ${PROJECT_BINARY_DIR}/blobtreeConfigVersion.cmake
        DESTINATION ${BLOBTREE_CMAKE_DIR})
