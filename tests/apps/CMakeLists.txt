# Tests of the blobtree command line: they run the built executable.
if(TARGET blobtree)
    blobtree_add_test(apps SOURCES test_cli.cpp test_faults.cpp test_plugins.cpp test_progress.cpp
                      ${PROJECT_SOURCE_DIR}/apps/progress.cpp
                      DEPS blobtree::scene blobtree::polygonize)
    add_dependencies(test_apps blobtree)
    target_link_libraries(test_apps PRIVATE util)  # openpty
    target_compile_definitions(test_apps PRIVATE
        BLOBTREE_EXE="$<TARGET_FILE:blobtree>"
        BLOBTREE_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        BLOBTREE_HAVE_OPENVDB=$<BOOL:$<TARGET_EXISTS:blobtree_vdb>>
        BLOBTREE_HAVE_OPENMESH=$<BOOL:$<TARGET_EXISTS:blobtree_openmesh>>)
    # The command line's adapter plugins (built with it)
    foreach(plugin openmesh vdb)
        if(TARGET blobtree_cli_${plugin})
            string(TOUPPER ${plugin} _upper)
            target_compile_definitions(test_apps PRIVATE
                BLOBTREE_${_upper}_PLUGIN="$<TARGET_FILE:blobtree_cli_${plugin}>")
        endif()
    endforeach()
endif()
if(TARGET blobtree AND TARGET example_molecule)
    add_dependencies(test_apps example_molecule example_figure example_bracket)
    target_compile_definitions(test_apps PRIVATE
        BLOBTREE_EXAMPLE_DIR="$<TARGET_FILE_DIR:example_molecule>")
endif()
