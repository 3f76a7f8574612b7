blobtree_add_test(tree
    SOURCES test_tree.cpp test_program.cpp
    DEPS blobtree::tree)
