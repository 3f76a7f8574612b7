find_package(TBB REQUIRED)
find_package(PNG REQUIRED)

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
    PRIVATE_DEPS TBB::tbb PNG::PNG)
