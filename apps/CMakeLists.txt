# The blobtree command line. The executable links the core libraries only (they write the mesh
# files); the adapters it uses (blobtree::openmesh for reading mesh files in `verify`,
# blobtree::vdb for .vdb files and volumeToMesh) are in plugin modules that it opens only for
# the commands that need them (adapter_plugin.h, adapters.h), so that the other commands start
# without loading OpenMesh, OpenVDB and their dependencies. In a build without an adapter, the
# commands and options that need it refuse to run (exit status 2).
find_package(CLI11 REQUIRED)

# Where the plugins are installed, and the same directory relative to the executable's.
set(BLOBTREE_INSTALL_BINDIR bin)
set(BLOBTREE_INSTALL_PLUGINDIR lib/blobtree)
file(RELATIVE_PATH _blobtree_plugin_relative_dir "/prefix/${BLOBTREE_INSTALL_BINDIR}"
     "/prefix/${BLOBTREE_INSTALL_PLUGINDIR}")

# The adapters' interfaces (mesh_io.h, vdb.h), which hold no OpenMesh or OpenVDB types, for the
# executable and the plugins' interface (adapter_plugin.h).
add_library(blobtree_cli_adapter_headers INTERFACE)
target_include_directories(blobtree_cli_adapter_headers INTERFACE
    ${PROJECT_SOURCE_DIR}/polygonize/openmesh/include ${PROJECT_SOURCE_DIR}/polygonize/vdb/include)
target_link_libraries(blobtree_cli_adapter_headers INTERFACE blobtree::polygonize)

# The subcommands' shared pieces (cli_common.h: input reading, the CSV rows of `eval` and
# `trace`, output files), also linked by the fuzz targets in fuzz/.
add_library(blobtree_cli_common STATIC cli_common.cpp)
target_include_directories(blobtree_cli_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(blobtree_cli_common PUBLIC blobtree::scene blobtree::raymarch
                      blobtree::io CLI11::CLI11 PRIVATE blobtree_options blobtree_parallel)

add_executable(blobtree main.cpp progress.cpp adapters.cpp cmd_info.cpp
    cmd_eval.cpp cmd_trace.cpp cmd_render.cpp cmd_mesh.cpp cmd_sample.cpp cmd_verify.cpp)
target_link_libraries(blobtree PRIVATE blobtree_cli_common blobtree::scene blobtree::raymarch
                      blobtree::polygonize blobtree::io blobtree_cli_adapter_headers
                      CLI11::CLI11 blobtree_options ${CMAKE_DL_LIBS})
# Only the shared libraries that are used are loaded at start-up.
target_link_options(blobtree PRIVATE -Wl,--as-needed)
target_compile_definitions(blobtree PRIVATE BLOBTREE_VERSION_STRING="${PROJECT_VERSION}"
    BLOBTREE_PLUGIN_RELATIVE_DIR="${_blobtree_plugin_relative_dir}"
    BLOBTREE_HAVE_OPENVDB=$<BOOL:$<TARGET_EXISTS:blobtree_vdb>>
    BLOBTREE_HAVE_OPENMESH=$<BOOL:$<TARGET_EXISTS:blobtree_openmesh>>)
install(TARGETS blobtree RUNTIME DESTINATION ${BLOBTREE_INSTALL_BINDIR})

# blobtree_add_cli_plugin(name adapter): the module libblobtree_cli_<name>.so from
# plugin_<name>.cpp, linking the adapter's static library into it with every symbol hidden
# but the entry point. Built beside the executable (where the build tree's executable looks),
# installed into BLOBTREE_INSTALL_PLUGINDIR; it keeps the run path of its dependencies outside
# the system directories.
function(blobtree_add_cli_plugin name adapter)
    add_library(blobtree_cli_${name} MODULE plugin_${name}.cpp)
    target_link_libraries(blobtree_cli_${name} PRIVATE ${adapter} blobtree_cli_adapter_headers
                          blobtree_options)
    target_compile_definitions(blobtree_cli_${name} PRIVATE
                               BLOBTREE_VERSION_STRING="${PROJECT_VERSION}")
    set_target_properties(blobtree_cli_${name} PROPERTIES
        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
        LIBRARY_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:blobtree>
        INSTALL_RPATH_USE_LINK_PATH ON)
    target_link_options(blobtree_cli_${name} PRIVATE -Wl,--exclude-libs,ALL -Wl,--as-needed)
    # Every symbol resolved at link time (a sanitizer's runtime, or that of the fuzzers'
    # coverage instrumentation, may be left to the executable)
    if(NOT BLOBTREE_SANITIZE AND NOT BLOBTREE_FUZZ)
        target_link_options(blobtree_cli_${name} PRIVATE -Wl,--no-undefined)
    endif()
    add_dependencies(blobtree blobtree_cli_${name})
    install(TARGETS blobtree_cli_${name} LIBRARY DESTINATION ${BLOBTREE_INSTALL_PLUGINDIR})
endfunction()
if(TARGET blobtree_openmesh)
    blobtree_add_cli_plugin(openmesh blobtree::openmesh)
endif()
if(TARGET blobtree_vdb)
    blobtree_add_cli_plugin(vdb blobtree::vdb)
endif()
