# blobtree::vdb: SampledGrid <-> openvdb::FloatGrid, .vdb files, OpenVDB's volumeToMesh.
# OpenVDB's find module lives in its own directory on Debian; it also finds TBB, Boost
# iostreams (headers: libboost-iostreams-dev) and Blosc.
set(BLOBTREE_OPENVDB_MODULE_DIR /usr/lib/x86_64-linux-gnu/cmake/OpenVDB CACHE PATH
    "Directory of OpenVDB's FindOpenVDB.cmake")
list(APPEND CMAKE_MODULE_PATH ${BLOBTREE_OPENVDB_MODULE_DIR})
# FindOpenVDB sets BUILD_SHARED_LIBS ON (for Boost); keep the project's choice
set(_blobtree_shared ${BUILD_SHARED_LIBS})
find_package(OpenVDB QUIET)
set(BUILD_SHARED_LIBS ${_blobtree_shared})
if(NOT OpenVDB_FOUND)
    message(STATUS "OpenVDB not found: blobtree::vdb is not built (-DBLOBTREE_WITH_OPENVDB=OFF "
                   "silences this)")
    return()
endif()
blobtree_add_module(vdb
    SOURCES src/vdb.cpp
    DEPS blobtree::polygonize OpenVDB::openvdb
    PRIVATE_DEPS TBB::tbb)
