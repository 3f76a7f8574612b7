# blobtree::vdb: SampledGrid <-> openvdb::FloatGrid, .vdb files, OpenVDB's volumeToMesh.
# Built when BLOBTREE_WITH_OPENVDB is ON; then OpenVDB is required. OpenVDB's find module lives
# in its own directory (found by BlobtreeOpenVDBModule); it also finds TBB, Boost iostreams
# (headers: libboost-iostreams-dev) and Blosc.
include(BlobtreeOpenVDBModule)
# FindOpenVDB sets BUILD_SHARED_LIBS ON (for Boost); keep the project's choice
set(_blobtree_shared ${BUILD_SHARED_LIBS})
find_package(OpenVDB QUIET)
set(BUILD_SHARED_LIBS ${_blobtree_shared})
if(NOT OpenVDB_FOUND)
    message(FATAL_ERROR "BLOBTREE_WITH_OPENVDB is ON but OpenVDB was not found (FindOpenVDB.cmake "
                        "directory: '${BLOBTREE_OPENVDB_MODULE_DIR}'). Install OpenVDB (Debian: "
                        "libopenvdb-dev libboost-iostreams-dev), set BLOBTREE_OPENVDB_MODULE_DIR "
                        "or OpenVDB_ROOT, or configure with -DBLOBTREE_WITH_OPENVDB=OFF.")
endif()
blobtree_add_module(vdb
    SOURCES src/vdb.cpp
    DEPS blobtree::polygonize OpenVDB::openvdb
    PRIVATE_DEPS TBB::tbb)
