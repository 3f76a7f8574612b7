# Puts the directory of OpenVDB's find module (FindOpenVDB.cmake; OpenVDB installs no package
# config file) on CMAKE_MODULE_PATH. Used by the build and, installed beside blobtreeConfig.cmake,
# by find_package(blobtree), so the installed config holds no path of the build machine.
#
# OpenVDB installs the module beside its library, in <libdir>/cmake/OpenVDB (Debian:
# /usr/lib/<arch>/cmake/OpenVDB; a default OpenVDB install: <prefix>/lib/cmake/OpenVDB or
# lib64/...). The search looks there, next to the libopenvdb that find_library finds (which
# honours CMAKE_PREFIX_PATH, OpenVDB_ROOT and the system directories), then in
# CMAKE_MODULE_PATH and under the prefixes. BLOBTREE_OPENVDB_MODULE_DIR set by hand wins.
if(NOT BLOBTREE_OPENVDB_MODULE_DIR)
    find_library(BLOBTREE_OPENVDB_LIBRARY_FOR_MODULE NAMES openvdb
                 HINTS ${OpenVDB_ROOT} $ENV{OpenVDB_ROOT} PATH_SUFFIXES lib lib64)
    mark_as_advanced(BLOBTREE_OPENVDB_LIBRARY_FOR_MODULE)
    set(_blobtree_openvdb_hints ${CMAKE_MODULE_PATH})
    if(BLOBTREE_OPENVDB_LIBRARY_FOR_MODULE)
        get_filename_component(_blobtree_openvdb_libdir "${BLOBTREE_OPENVDB_LIBRARY_FOR_MODULE}"
                               DIRECTORY)
        list(PREPEND _blobtree_openvdb_hints "${_blobtree_openvdb_libdir}/cmake/OpenVDB")
    endif()
    find_path(BLOBTREE_OPENVDB_MODULE_DIR FindOpenVDB.cmake
        HINTS ${_blobtree_openvdb_hints}
        PATHS ${CMAKE_PREFIX_PATH} ${CMAKE_SYSTEM_PREFIX_PATH}
        PATH_SUFFIXES lib/cmake/OpenVDB lib64/cmake/OpenVDB
                      lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB
        DOC "Directory of OpenVDB's FindOpenVDB.cmake")
    unset(_blobtree_openvdb_hints)
    unset(_blobtree_openvdb_libdir)
endif()
if(BLOBTREE_OPENVDB_MODULE_DIR AND NOT BLOBTREE_OPENVDB_MODULE_DIR IN_LIST CMAKE_MODULE_PATH)
    list(APPEND CMAKE_MODULE_PATH "${BLOBTREE_OPENVDB_MODULE_DIR}")
endif()
