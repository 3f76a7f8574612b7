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
# clang does not search GCC's own include directory, which holds quadmath.h: give it a copy of
# the header alone (the directory's other headers would shadow clang's own)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    file(GLOB _quadmath_headers /usr/lib/gcc/${CMAKE_LIBRARY_ARCHITECTURE}/*/include/quadmath.h)
    if(_quadmath_headers)
        list(GET _quadmath_headers -1 _quadmath_header)
        get_filename_component(_quadmath_dir ${_quadmath_header} DIRECTORY)
        foreach(_header quadmath.h quadmath_weak.h)
            configure_file(${_quadmath_dir}/${_header}
                           ${CMAKE_CURRENT_BINARY_DIR}/quadmath/${_header} COPYONLY)
        endforeach()
        target_include_directories(test_raymarch SYSTEM PRIVATE
                                   ${CMAKE_CURRENT_BINARY_DIR}/quadmath)
    endif()
endif()
