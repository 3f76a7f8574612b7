blobtree_add_test(io SOURCES test_file.cpp DEPS blobtree::io)
