# The blobtree command line. The adapters are linked when they are built; the commands and
# options that need a missing one refuse to run (exit status 2).
find_package(CLI11 REQUIRED)

add_executable(blobtree main.cpp cli_common.cpp progress.cpp cmd_info.cpp cmd_eval.cpp
    cmd_trace.cpp cmd_render.cpp cmd_mesh.cpp cmd_sample.cpp cmd_verify.cpp)
target_link_libraries(blobtree PRIVATE blobtree::scene blobtree::raymarch blobtree::polygonize
                      blobtree::io CLI11::CLI11 blobtree_options)
if(TARGET blobtree_vdb)
    target_link_libraries(blobtree PRIVATE blobtree::vdb)
endif()
if(TARGET blobtree_openmesh)
    target_link_libraries(blobtree PRIVATE blobtree::openmesh)
endif()
target_compile_definitions(blobtree PRIVATE BLOBTREE_VERSION_STRING="${PROJECT_VERSION}"
    BLOBTREE_HAVE_OPENVDB=$<BOOL:$<TARGET_EXISTS:blobtree_vdb>>
    BLOBTREE_HAVE_OPENMESH=$<BOOL:$<TARGET_EXISTS:blobtree_openmesh>>)
install(TARGETS blobtree RUNTIME DESTINATION bin)
