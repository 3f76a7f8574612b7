# Benchmarks: built with -DBLOBTREE_BUILD_BENCHMARKS=ON (scripts/bench.sh does this).
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
set(BLOBTREE_BENCH_FLAGS "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_BUILD_TYPE} ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}}")
if(BLOBTREE_NATIVE)
    string(APPEND BLOBTREE_BENCH_FLAGS " -march=native")
endif()

add_executable(bench_eval bench_eval.cpp)
target_link_libraries(bench_eval PRIVATE blobtree::tree blobtree_options)
target_compile_definitions(bench_eval PRIVATE BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}")

foreach(dir raymarch polygonize reliability particles)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
        add_subdirectory(${dir})
    endif()
endforeach()

add_executable(bench_povray bench_povray.cpp)
target_link_libraries(bench_povray PRIVATE blobtree::raymarch blobtree_options)
target_compile_definitions(bench_povray PRIVATE BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}")

add_executable(bench_rays bench_rays.cpp)
target_link_libraries(bench_rays PRIVATE blobtree::raymarch blobtree_options)
target_compile_definitions(bench_rays PRIVATE BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}")

# The command line as users run it (whole processes) against POV-Ray and Blender
find_package(PNG REQUIRED)
add_executable(bench_cli bench_cli.cpp)
target_link_libraries(bench_cli PRIVATE blobtree::scene blobtree::tree PNG::PNG blobtree_options)
target_compile_definitions(bench_cli PRIVATE BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}"
    BLOBTREE_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
if(TARGET blobtree)
    add_dependencies(bench_cli blobtree)
    target_compile_definitions(bench_cli PRIVATE BLOBTREE_BENCH_CLI="$<TARGET_FILE:blobtree>")
else()
    target_compile_definitions(bench_cli PRIVATE BLOBTREE_BENCH_CLI="blobtree")
endif()
