# Tests of sampling, marching cubes, mesh checks and files, and the OpenVDB and OpenMesh adapters (the
# adapter tests only when the adapters are built).
set(_sources test_mesh.cpp test_mesh_files.cpp test_sampling.cpp test_marching_cubes.cpp test_verify.cpp)
set(_deps blobtree::polygonize)
if(TARGET blobtree_vdb)
    list(APPEND _sources test_vdb.cpp)
    list(APPEND _deps blobtree::vdb)
endif()
if(TARGET blobtree_openmesh)
    list(APPEND _sources test_openmesh.cpp)
    list(APPEND _deps blobtree::openmesh)
endif()
blobtree_add_test(polygonize SOURCES ${_sources} DEPS ${_deps})
