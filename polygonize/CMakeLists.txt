# module polygonize: sparse block sampling, marching cubes straight from the field, the neutral
# IndexedMesh, mesh checks; optional adapters for OpenVDB (blobtree::vdb) and OpenMesh
# (blobtree::openmesh) in their own subdirectories and targets.
find_package(TBB REQUIRED)

blobtree_add_module(polygonize
    SOURCES
        src/indexed_mesh.cpp
        src/block_select.cpp
        src/sampling.cpp
        src/marching_cubes.cpp
        src/mc_cell.cpp
        src/mc_vertex.cpp
        src/mesh_bvh.cpp
        src/verify.cpp
        src/atomic_file.cpp
    DEPS blobtree::tree blobtree::raymarch
    PRIVATE_DEPS TBB::tbb)

option(BLOBTREE_WITH_OPENVDB "Build the OpenVDB adapter blobtree::vdb" ON)
option(BLOBTREE_WITH_OPENMESH "Build the OpenMesh adapter blobtree::openmesh" ON)
if(BLOBTREE_WITH_OPENVDB)
    add_subdirectory(vdb)
endif()
if(BLOBTREE_WITH_OPENMESH)
    add_subdirectory(openmesh)
endif()
