blobtree_add_module(tree
    SOURCES src/tree.cpp src/compile.cpp src/evaluator.cpp src/eval_point.cpp src/eval_batch.cpp
            src/eval_interval.cpp src/specialize.cpp src/ray_spans.cpp src/particles.cpp
            src/eval_lattice.cpp
    DEPS blobtree::fields
    PRIVATE_DEPS blobtree_parallel)
# The batch, lattice and density loops take square roots (cubic spline kernel): without errno
# for the math functions (nothing reads it; no value changes) GCC vectorises sqrt instead of
# guarding each call.
set_source_files_properties(src/eval_batch.cpp src/eval_lattice.cpp src/particles.cpp
    PROPERTIES COMPILE_OPTIONS -fno-math-errno)
