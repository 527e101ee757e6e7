# OpenVDB and OpenImageIO behind plain C headers. The C++ is in two modules the library opens
# the first time it needs them (module.h), so a process that touches neither maps neither: the
# OpenVDB one (grids, .vdb files, the store's blocks) and the OpenImageIO one (image formats
# other than PNG; it maps OpenVDB too, through OpenImageIO). sv_vdbwrap is the C side: the
# loader and the trampolines of sv_vdb.h.
if(SV_FUZZ)
  return()
endif()

add_library(sv_vdbwrap STATIC module.c vdb_stubs.c vdb_plain.c)
target_include_directories(sv_vdbwrap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include)
target_compile_options(sv_vdbwrap PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_compile_definitions(sv_vdbwrap PRIVATE SV_MODULE_INSTALL_DIR="${SV_MODULE_INSTALL_DIR}"
                           SV_MODULE_BUILD_DIR="${SV_MODULE_BUILD_DIR}")
target_link_libraries(sv_vdbwrap PUBLIC sv_core Threads::Threads ${CMAKE_DL_LIBS})
set_target_properties(sv_vdbwrap PROPERTIES C_VISIBILITY_PRESET hidden) # as supervox_lib (src/)

# A module exports its entry point alone and leaves no symbol undefined but its libraries'.
function(sv_module target)
  add_library(${target} MODULE ${ARGN} module_host.cpp)
  set_target_properties(${target} PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${SV_MODULE_BUILD_DIR}
                        C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include
                             ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(${target} PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
  target_link_options(${target} PRIVATE -Wl,--no-undefined -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/module.map)
  set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/module.map)
  add_dependencies(sv_vdbwrap ${target}) # whatever links the library finds its modules built
endfunction()
sv_module(sv_openvdb vdb_grid.cpp vdb_io.cpp vdb_plain.c)
target_link_libraries(sv_openvdb PRIVATE OpenVDB::openvdb)
sv_module(sv_openimageio oiio_image.cpp)
target_link_libraries(sv_openimageio PRIVATE OpenImageIO::OpenImageIO)

install(TARGETS sv_openvdb sv_openimageio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/supervox)
