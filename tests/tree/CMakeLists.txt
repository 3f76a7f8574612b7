blobtree_add_test(tree
    SOURCES test_tree.cpp test_program.cpp test_ray_spans.cpp test_particles.cpp
            test_batch_kernels.cpp
    DEPS blobtree::tree)
