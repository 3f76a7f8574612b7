blobtree_add_test(scene
    SOURCES test_scene_bad.cpp test_scene_load.cpp test_scene_roundtrip.cpp test_scene_deep.cpp
            test_scene_kinds.cpp test_scene_particles.cpp
    DEPS blobtree::scene)
target_compile_definitions(test_scene PRIVATE
    BLOBTREE_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
