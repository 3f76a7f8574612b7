blobtree_add_module(tree
    SOURCES src/tree.cpp src/compile.cpp src/evaluator.cpp src/bvh.cpp src/ray_spans.cpp
    DEPS blobtree::fields)
