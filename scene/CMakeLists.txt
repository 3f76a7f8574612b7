# module scene: JSON scene files <-> Tree, camera, lights, image settings, material
find_package(nlohmann_json 3 REQUIRED)

blobtree_add_module(scene
    SOURCES src/scene_reader.cpp src/tree_reader.cpp src/leaf_reader.cpp
            src/transform_reader.cpp src/node_kinds.cpp src/json_input.cpp
            src/scene_writer.cpp src/scene_common.cpp src/json_document.cpp
    DEPS blobtree::tree blobtree::io nlohmann_json::nlohmann_json)
