blobtree_add_test(raymarch
    SOURCES
        test_slab.cpp
        test_sphere.cpp
        test_triangle.cpp
        test_polynomial.cpp
        test_torus.cpp
        test_quadric.cpp
        test_superquadric.cpp
        test_polynomial_surface.cpp
        test_ray_intervals.cpp
        test_instancing.cpp
        test_blob_intersector.cpp
        test_blob_features.cpp
        test_exact_allow_list.cpp
        test_csg_exact.cpp
        test_any_hit.cpp
        test_png.cpp
        test_parallel.cpp
    DEPS blobtree::raymarch blobtree_parallel)
# __float128 references use sqrtq and friends
target_link_libraries(test_raymarch PRIVATE quadmath)
# The PNG test reads its file back
find_package(PNG REQUIRED)
target_link_libraries(test_raymarch PRIVATE PNG::PNG)
