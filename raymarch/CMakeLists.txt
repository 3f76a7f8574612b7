find_package(TBB REQUIRED)
find_package(PNG REQUIRED)

# The threading layer (detail/blobtree/detail/parallel.h) for raymarch, polygonize and their
# tests, with the backend BLOBTREE_THREADS; only in the build tree (the export set names it
# because the static libraries link it).
add_library(blobtree_parallel INTERFACE)
target_include_directories(blobtree_parallel INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/detail>)
if(BLOBTREE_THREADS STREQUAL "std")
    target_compile_definitions(blobtree_parallel INTERFACE BLOBTREE_THREADS_STD=1)
    target_link_libraries(blobtree_parallel INTERFACE Threads::Threads)
else()
    target_link_libraries(blobtree_parallel INTERFACE TBB::tbb)
endif()
install(TARGETS blobtree_parallel EXPORT blobtreeTargets)

# Exact ray–shape tests, CSG on ray intervals, polynomial root finders.
blobtree_add_module(raymarch
    SOURCES
        src/polynomial.cpp
        src/sphere.cpp
        src/triangle.cpp
        src/quadric.cpp
        src/torus.cpp
        src/superquadric.cpp
        src/polynomial_surface.cpp
        src/ray_intervals.cpp
        src/shape_intervals.cpp
        src/blob_intersector.cpp
        src/csg_scene.cpp
        src/render.cpp
        src/png.cpp
    DEPS blobtree::tree blobtree::io
    PRIVATE_DEPS blobtree_parallel PNG::PNG)
