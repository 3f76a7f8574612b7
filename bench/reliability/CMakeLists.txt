# Stress figures of docs/RELIABILITY.md: rays against a long double reference, meshes of random
# trees, the Lipschitz audit, secondary rays, bad inputs and large inputs through the command
# line. Pulled in by add_subdirectory(reliability) from bench/CMakeLists.txt.
add_executable(bench_stress bench_stress.cpp)
target_link_libraries(bench_stress PRIVATE blobtree::polygonize blobtree::raymarch quadmath)
if(TARGET blobtree_options)
    target_link_libraries(bench_stress PRIVATE blobtree_options)
endif()
if(TARGET blobtree)
    add_dependencies(bench_stress blobtree)
    target_compile_definitions(bench_stress PRIVATE BLOBTREE_BENCH_CLI="$<TARGET_FILE:blobtree>")
else()
    target_compile_definitions(bench_stress PRIVATE BLOBTREE_BENCH_CLI="blobtree")
endif()
target_compile_definitions(bench_stress PRIVATE
    BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}"
    BLOBTREE_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
