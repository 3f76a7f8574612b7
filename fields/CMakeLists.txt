blobtree_add_module(fields
    SOURCES src/math.cpp src/kernels.cpp src/skeletons.cpp src/implicit.cpp src/bvh.cpp
    DEPS Eigen3::Eigen)
