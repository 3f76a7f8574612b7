blobtree_add_test(fields
    SOURCES test_math.cpp test_kernels.cpp test_skeletons.cpp test_implicit.cpp test_roots.cpp
    DEPS blobtree::fields)
