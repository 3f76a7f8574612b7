# module polygonize: sparse block sampling, marching cubes straight from the field, the neutral
# IndexedMesh, its files (OBJ, PLY, STL, OFF), mesh checks; optional adapters for OpenVDB (blobtree::vdb) and OpenMesh
# (blobtree::openmesh) in their own subdirectories and targets.
find_package(TBB REQUIRED)

blobtree_add_module(polygonize
    SOURCES
        src/indexed_mesh.cpp
        src/mesh_files.cpp
        src/mesh_file_readers.cpp
        src/block_select.cpp
        src/sampling.cpp
        src/marching_cubes.cpp
        src/mc_cell.cpp
        src/mc_vertex.cpp
        src/mesh_bvh.cpp
        src/verify.cpp
    DEPS blobtree::tree blobtree::raymarch blobtree::io
    PRIVATE_DEPS blobtree_parallel)

# The adapters (options BLOBTREE_WITH_OPENVDB and BLOBTREE_WITH_OPENMESH, top level)
if(BLOBTREE_WITH_OPENVDB)
    add_subdirectory(vdb)
endif()
if(BLOBTREE_WITH_OPENMESH)
    add_subdirectory(openmesh)
endif()
