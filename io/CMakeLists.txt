# module io: whole-file reading with a size limit, files that appear complete or not at all,
# and IoError; the text cursor and PLY header the file readers share; particle files (VTK, PLY,
# XYZ, CSV, PDB, mmCIF). Depends only on fields (for the Error base and Vec3), so that every
# module that reads or writes files (raymarch's PNG, polygonize's adapters, scene, the command
# line) shares it.
blobtree_add_module(io
    SOURCES
        src/file.cpp
        src/ply_format.cpp
        src/particle_files.cpp
        src/particle_files_vtk.cpp
        src/particle_files_ply.cpp
        src/particle_files_atoms.cpp
    DEPS blobtree::fields)
