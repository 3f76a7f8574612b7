# Example programs: each builds a model through the API, prints a summary and writes its scene
# (the committed copies are in scenes/).
foreach(example molecule figure bracket)
    add_executable(example_${example} ${example}.cpp)
    target_link_libraries(example_${example} PRIVATE blobtree::scene blobtree_options)
endforeach()
