# blobtree::openmesh: IndexedMesh <-> OpenMesh TriMesh, OBJ/PLY/STL/OFF through OpenMesh's IO.
find_package(OpenMesh QUIET)
if(NOT OpenMesh_FOUND)
    message(STATUS "OpenMesh not found: blobtree::openmesh is not built "
                   "(-DBLOBTREE_WITH_OPENMESH=OFF silences this)")
    return()
endif()
blobtree_add_module(openmesh
    SOURCES src/openmesh.cpp
    DEPS blobtree::polygonize OpenMeshCore)
# OpenMesh's headers need M_PI and friends
target_compile_definitions(blobtree_openmesh PUBLIC _USE_MATH_DEFINES)
