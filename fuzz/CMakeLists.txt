# Fuzz targets (docs/FUZZING.md). Each target is one source fuzz_<name>.cpp defining
# LLVMFuzzerTestOneInput. Two executables are made of it:
#  - replay_<name>: the function run once on every file of fuzz/corpus/<name>/ and
#    fuzz/regressions/<name>/ (replay_main.cpp), in every build; ctest "fuzz:<name>".
#  - fuzz_<name>: the libFuzzer binary (-fsanitize=fuzzer), with BLOBTREE_FUZZ only.
# With BLOBTREE_FUZZ the code named by BLOBTREE_FUZZ_COVERAGE is compiled with coverage
# instrumentation (-fsanitize=fuzzer-no-link) so that the fuzzers see its edges: ALL (the
# default) instruments every blobtree library, test and tool, through blobtree_options; a list
# instruments only those library targets (blobtree_scene) and source files under a module's
# src/ (polygonize/src/mesh_file_readers.cpp), which keeps the rest of the build, the tests
# included, at the sanitizers' speed. libFuzzer's runtime and main are linked into fuzz_<name>
# only.
set(BLOBTREE_FUZZ_COVERAGE ALL CACHE STRING
    "With BLOBTREE_FUZZ: ALL, or the library targets and module source files to instrument")
if(BLOBTREE_FUZZ)
    target_link_options(blobtree_options INTERFACE -fsanitize=fuzzer-no-link)
    if(BLOBTREE_FUZZ_COVERAGE STREQUAL "ALL")
        target_compile_options(blobtree_options INTERFACE -fsanitize=fuzzer-no-link)
    else()
        foreach(_entry ${BLOBTREE_FUZZ_COVERAGE})
            if(TARGET ${_entry})
                target_compile_options(${_entry} PRIVATE -fsanitize=fuzzer-no-link)
            elseif(EXISTS ${PROJECT_SOURCE_DIR}/${_entry} AND _entry MATCHES "^(.+)/src/[^/]+$")
                set_source_files_properties(${PROJECT_SOURCE_DIR}/${_entry}
                    DIRECTORY ${PROJECT_SOURCE_DIR}/${CMAKE_MATCH_1}
                    PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
            else()
                message(FATAL_ERROR "BLOBTREE_FUZZ_COVERAGE: '${_entry}' is neither a target nor "
                                    "a source file <module>/src/<file> of this project")
            endif()
        endforeach()
    endif()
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
blobtree_add_fuzz_target(particle_files DEPS blobtree::io)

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
