blobtree_add_test(io SOURCES test_file.cpp test_particle_files.cpp DEPS blobtree::io)
