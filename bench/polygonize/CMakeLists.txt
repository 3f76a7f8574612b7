# Meshing benchmark: needs both adapters (OpenVDB's volumeToMesh, OpenMesh to read Blender's
# meshes).
if(NOT TARGET blobtree_vdb OR NOT TARGET blobtree_openmesh)
    message(STATUS "bench_polygonize needs blobtree::vdb and blobtree::openmesh: not built")
    return()
endif()
find_package(TBB REQUIRED)
add_executable(bench_polygonize bench_polygonize.cpp)
target_link_libraries(bench_polygonize PRIVATE blobtree::polygonize blobtree::vdb
                      blobtree::openmesh blobtree_options TBB::tbb)
target_compile_definitions(bench_polygonize PRIVATE
    BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}"
    BLOBTREE_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
