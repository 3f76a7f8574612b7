# The blobtree command line.
find_package(CLI11 REQUIRED)

add_executable(blobtree main.cpp cli_common.cpp cmd_info.cpp cmd_eval.cpp cmd_trace.cpp cmd_render.cpp
    cmd_mesh.cpp cmd_sample.cpp cmd_verify.cpp)
target_link_libraries(blobtree PRIVATE blobtree::scene blobtree::raymarch blobtree::polygonize
                      blobtree::vdb blobtree::openmesh CLI11::CLI11 blobtree_options)
target_compile_definitions(blobtree PRIVATE BLOBTREE_VERSION_STRING="${PROJECT_VERSION}")
install(TARGETS blobtree RUNTIME DESTINATION bin)
