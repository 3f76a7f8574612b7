# Particle-set benchmark: our `particles` leaf meshed (the whole `blobtree mesh` process and the
# same steps in process) against OpenVDB's ParticlesToLevelSet + volumeToMesh. Needs
# blobtree::vdb (OpenVDB); pulled in by add_subdirectory(particles) from bench/CMakeLists.txt.
if(NOT TARGET blobtree_vdb)
    message(STATUS "bench_particles needs blobtree::vdb (OpenVDB): not built")
    return()
endif()
find_package(TBB REQUIRED)
add_executable(bench_particles bench_particles.cpp)
# The portable random draws of the tests (tests/support/random.h)
target_include_directories(bench_particles PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/support)
target_link_libraries(bench_particles PRIVATE blobtree::polygonize blobtree::vdb blobtree::io
                      blobtree::tree blobtree_options TBB::tbb)
# The command line it runs: the build tree's, or the one on the PATH
set(_blobtreeBenchCli blobtree)
if(TARGET blobtree)
    add_dependencies(bench_particles blobtree)
    set(_blobtreeBenchCli "$<TARGET_FILE:blobtree>")
endif()
target_compile_definitions(bench_particles PRIVATE BLOBTREE_BENCH_FLAGS="${BLOBTREE_BENCH_FLAGS}"
    BLOBTREE_BENCH_CLI="${_blobtreeBenchCli}")
