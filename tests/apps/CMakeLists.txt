# Tests of the blobtree command line: they run the built executable.
if(TARGET blobtree)
    blobtree_add_test(apps SOURCES test_cli.cpp DEPS blobtree::scene)
    add_dependencies(test_apps blobtree)
    target_compile_definitions(test_apps PRIVATE
        BLOBTREE_EXE="$<TARGET_FILE:blobtree>"
        BLOBTREE_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
if(TARGET blobtree AND TARGET example_molecule)
    add_dependencies(test_apps example_molecule example_figure example_bracket)
    target_compile_definitions(test_apps PRIVATE
        BLOBTREE_EXAMPLE_DIR="$<TARGET_FILE_DIR:example_molecule>")
endif()
