# Fuzz targets (docs/FUZZING.md). Each target is one source fuzz_<name>.cpp defining
# LLVMFuzzerTestOneInput. Two executables are made of it:
#  - replay_<name>: the function run once on every file of fuzz/corpus/<name>/ and
#    fuzz/regressions/<name>/ (replay_main.cpp), in every build; ctest "fuzz:<name>".
#  - fuzz_<name>: the libFuzzer binary (-fsanitize=fuzzer), with BLOBTREE_FUZZ only.
# With BLOBTREE_FUZZ every blobtree library, test and tool is compiled with coverage
# instrumentation (-fsanitize=fuzzer-no-link, through blobtree_options) so that the fuzzers
# see the libraries' edges; libFuzzer's runtime and main are linked into fuzz_<name> only.
if(BLOBTREE_FUZZ)
    target_compile_options(blobtree_options INTERFACE -fsanitize=fuzzer-no-link)
    target_link_options(blobtree_options INTERFACE -fsanitize=fuzzer-no-link)
endif()

# blobtree_add_fuzz_target(name DEPS ...)
function(blobtree_add_fuzz_target name)
    cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
    if(BLOBTREE_BUILD_TESTS)
        add_executable(replay_${name} replay_main.cpp fuzz_${name}.cpp)
        target_link_libraries(replay_${name} PRIVATE blobtree_options ${ARG_DEPS})
        add_test(NAME fuzz:${name}
                 COMMAND replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                         ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
        # Some regression inputs made a reader loop forever: fail in minutes, not ctest's 25
        set_tests_properties(fuzz:${name} PROPERTIES TIMEOUT 300)
    endif()
    if(BLOBTREE_FUZZ)
        add_executable(fuzz_${name} fuzz_${name}.cpp)
        target_link_libraries(fuzz_${name} PRIVATE blobtree_options ${ARG_DEPS})
        target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
        target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    endif()
endfunction()

blobtree_add_fuzz_target(scene DEPS blobtree::scene blobtree::raymarch blobtree::polygonize)

if(TARGET blobtree_openmesh)
    blobtree_add_fuzz_target(mesh_files DEPS blobtree::polygonize blobtree::openmesh)
    set(_blobtree_fuzz_openmesh 1)
else()
    blobtree_add_fuzz_target(mesh_files DEPS blobtree::polygonize)
    set(_blobtree_fuzz_openmesh 0)
endif()
foreach(_target replay_mesh_files fuzz_mesh_files)
    if(TARGET ${_target})
        target_compile_definitions(${_target} PRIVATE
                                   BLOBTREE_FUZZ_OPENMESH=${_blobtree_fuzz_openmesh})
    endif()
endforeach()

if(TARGET blobtree_cli_common)
    blobtree_add_fuzz_target(csv DEPS blobtree_cli_common)
endif()
