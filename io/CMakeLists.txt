# module io: whole-file reading with a size limit, files that appear complete or not at all,
# and IoError. Depends only on fields (for the Error base), so that every module that reads or
# writes files (raymarch's PNG, polygonize's adapters, scene, the command line) shares it.
blobtree_add_module(io
    SOURCES src/file.cpp
    DEPS blobtree::fields)
