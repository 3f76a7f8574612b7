# A separate project that uses an installed blobtree through find_package.
cmake_minimum_required(VERSION 3.20)
project(blobtree_downstream LANGUAGES CXX)
find_package(blobtree 0.1 REQUIRED)
add_executable(downstream main.cpp)
target_link_libraries(downstream PRIVATE blobtree::tree blobtree::raymarch blobtree::polygonize
                      blobtree::vdb blobtree::openmesh blobtree::scene)
