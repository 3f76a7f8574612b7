# Shared build settings and the module helper.
include(CheckCXXSourceCompiles)

# Fail early if the flags turn on finite-math-only: NaN checks would compile away.
set(CMAKE_REQUIRED_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${CMAKE_BUILD_TYPE}}")
check_cxx_source_compiles("
#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error finite math
#endif
int main() { return 0; }" BLOBTREE_NOT_FINITE_MATH_ONLY)
unset(CMAKE_REQUIRED_FLAGS)
if(NOT BLOBTREE_NOT_FINITE_MATH_ONLY)
    message(FATAL_ERROR "blobtree must not be built with -ffast-math or -ffinite-math-only: "
                        "its NaN and infinity checks would be compiled away.")
endif()

# Private build options (warnings, optimisation); never exported to users.
add_library(blobtree_options INTERFACE)
target_compile_options(blobtree_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wno-unused-parameter
                       $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(BLOBTREE_WARNINGS_AS_ERRORS)
    target_compile_options(blobtree_options INTERFACE -Werror)
endif()
if(BLOBTREE_NATIVE)
    target_compile_options(blobtree_options INTERFACE -march=native)
endif()
# The tests run with floating-point exceptions trapped (tests/support/fp_traps.h). GCC assumes
# by default that they may trap (-ftrapping-math) and does not evaluate a floating-point
# operation the source does not; clang does (both sides of a branch, a hoisted division)
# unless told not to.
if(BLOBTREE_BUILD_TESTS AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    target_compile_options(blobtree_options INTERFACE -ffp-exception-behavior=maytrap)
endif()
if(BLOBTREE_SANITIZE)
    target_compile_options(blobtree_options INTERFACE -fsanitize=address,undefined
                           -fsanitize=float-divide-by-zero -fno-omit-frame-pointer
                           -fno-sanitize-recover=undefined)
    # Undefined behaviour inside third-party headers that we cannot change (clang)
    if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        target_compile_options(blobtree_options INTERFACE
            -fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/cmake/sanitizer_ignorelist.txt)
    endif()
    target_link_options(blobtree_options INTERFACE -fsanitize=address,undefined
                        -fsanitize=float-divide-by-zero)
endif()
install(TARGETS blobtree_options EXPORT blobtreeTargets)

# blobtree_add_module(name SOURCES ... DEPS ... [PRIVATE_DEPS ...])
# Makes the library blobtree_<name> with alias blobtree::<name>, headers under
# <dir>/include/blobtree/<...>.
function(blobtree_add_module name)
    cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
    add_library(blobtree_${name} ${ARG_SOURCES})
    add_library(blobtree::${name} ALIAS blobtree_${name})
    set_target_properties(blobtree_${name} PROPERTIES EXPORT_NAME ${name})
    target_include_directories(blobtree_${name} PUBLIC
        $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
        $<INSTALL_INTERFACE:include>)
    target_compile_features(blobtree_${name} PUBLIC cxx_std_17)
    target_link_libraries(blobtree_${name} PUBLIC ${ARG_DEPS}
                          PRIVATE blobtree_options ${ARG_PRIVATE_DEPS})
    install(TARGETS blobtree_${name} EXPORT blobtreeTargets
            ARCHIVE DESTINATION lib LIBRARY DESTINATION lib RUNTIME DESTINATION bin)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION include)
endfunction()
