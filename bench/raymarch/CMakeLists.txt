# Micro-benchmark of the exact ray tests: sphere (geometric vs algebraic), triangle
# (Moller-Trumbore vs Badouel vs watertight), torus (closed form vs Sturm vs Laguerre).
# Pulled in by add_subdirectory(raymarch) from bench/CMakeLists.txt.
add_executable(bench_raytests bench_raytests.cpp)
# The __float128 reference helpers are shared with the tests
target_include_directories(bench_raytests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/raymarch)
target_link_libraries(bench_raytests PRIVATE blobtree::raymarch quadmath)
if(TARGET blobtree_options)
    target_link_libraries(bench_raytests PRIVATE blobtree_options)
endif()
# Record the flags the program was built with
string(TOUPPER "${CMAKE_BUILD_TYPE}" _blobtreeBenchBuildType)
set(_blobtreeBenchFlags "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_blobtreeBenchBuildType}}")
if(BLOBTREE_NATIVE)
    string(APPEND _blobtreeBenchFlags " -march=native")
endif()
target_compile_definitions(bench_raytests PRIVATE
    BLOBTREE_BENCH_FLAGS="${_blobtreeBenchFlags}"
    BLOBTREE_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
    BLOBTREE_BENCH_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")

# Exact CSG of implicit shapes: blobtree's exact and generic paths and POV-Ray 3.7 on the same
# scenes (runs the blobtree command line of this build tree, or --blobtree PATH).
add_executable(bench_csg bench_csg.cpp)
target_link_libraries(bench_csg PRIVATE blobtree::scene blobtree::raymarch)
if(TARGET blobtree_options)
    target_link_libraries(bench_csg PRIVATE blobtree_options)
endif()
if(TARGET blobtree)
    add_dependencies(bench_csg blobtree)
    target_compile_definitions(bench_csg PRIVATE BLOBTREE_BENCH_CLI="$<TARGET_FILE:blobtree>")
else()
    target_compile_definitions(bench_csg PRIVATE BLOBTREE_BENCH_CLI="blobtree")
endif()
target_compile_definitions(bench_csg PRIVATE
    BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}")
