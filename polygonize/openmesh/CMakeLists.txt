# blobtree::openmesh: IndexedMesh <-> OpenMesh TriMesh, OBJ/PLY/STL/OFF through OpenMesh's IO.
# Built when BLOBTREE_WITH_OPENMESH is ON; then OpenMesh is required.
find_package(OpenMesh QUIET)
if(NOT OpenMesh_FOUND)
    message(FATAL_ERROR "BLOBTREE_WITH_OPENMESH is ON but OpenMesh was not found. Install it "
                        "(Debian: libopenmesh-dev), set OpenMesh_DIR, or configure with "
                        "-DBLOBTREE_WITH_OPENMESH=OFF.")
endif()
blobtree_add_module(openmesh
    SOURCES src/openmesh.cpp
    DEPS blobtree::polygonize OpenMeshCore)
# OpenMesh's headers need M_PI and friends
target_compile_definitions(blobtree_openmesh PUBLIC _USE_MATH_DEFINES)
