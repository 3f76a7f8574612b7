blobtree_add_module(tree
    SOURCES src/tree.cpp src/compile.cpp src/evaluator.cpp src/eval_point.cpp src/eval_batch.cpp
            src/eval_interval.cpp src/specialize.cpp src/ray_spans.cpp src/particles.cpp
            src/eval_lattice.cpp
    DEPS blobtree::fields
    PRIVATE_DEPS blobtree_parallel)
