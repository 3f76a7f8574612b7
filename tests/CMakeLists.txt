find_package(Catch2 2 REQUIRED)
include(Catch)

# The Catch main is compiled once and linked into every test binary.
add_library(blobtree_catch_main OBJECT main.cpp)
target_link_libraries(blobtree_catch_main PUBLIC Catch2::Catch2)

# The modules whose tests run with floating-point traps (tests/support/fp_traps.h): the
# evaluation, ray and meshing code.
set(BLOBTREE_FP_TRAP_MODULES fields tree raymarch polygonize)

# A regular expression: when set, each test binary is built of only its sources whose names
# match (scripts/test-tsan.sh builds the threaded tests alone this way).
set(BLOBTREE_TEST_SOURCE_FILTER "" CACHE STRING "Build only the test sources matching this regex")

# blobtree_add_test(module SOURCES ... DEPS ...): one test binary per module.
function(blobtree_add_test module)
    cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
    if(BLOBTREE_TEST_SOURCE_FILTER)
        list(FILTER ARG_SOURCES INCLUDE REGEX "${BLOBTREE_TEST_SOURCE_FILTER}")
    endif()
    add_executable(test_${module} ${ARG_SOURCES} $<TARGET_OBJECTS:blobtree_catch_main>)
    target_include_directories(test_${module} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(test_${module} PRIVATE Catch2::Catch2 blobtree_options ${ARG_DEPS})
    # One value per property: catch_discover_tests passes each list element on as an argument
    set(traps "BLOBTREE_FP_TRAPS=unset:")
    if(module IN_LIST BLOBTREE_FP_TRAP_MODULES)
        set(traps "BLOBTREE_FP_TRAPS=set:1")
    endif()
    catch_discover_tests(test_${module} TEST_PREFIX "${module}:"
                         PROPERTIES ENVIRONMENT "BLOBTREE_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                                    ENVIRONMENT_MODIFICATION "${traps}")
endfunction()

set(BLOBTREE_TEST_MODULES "fields;io;tree;raymarch;scene;apps;polygonize" CACHE STRING
    "Test directories under tests/ to build")
foreach(dir ${BLOBTREE_TEST_MODULES})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
        add_subdirectory(${dir})
    endif()
endforeach()
