# The only C++ in supervox: OpenVDB and OpenImageIO behind plain C headers.
if(SV_FUZZ)
  return()
endif()
add_library(sv_vdbwrap STATIC vdb_grid.cpp vdb_io.cpp oiio_image.cpp)
target_include_directories(sv_vdbwrap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include)
target_compile_options(sv_vdbwrap PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_link_libraries(sv_vdbwrap PUBLIC sv_core PRIVATE OpenVDB::openvdb OpenImageIO::OpenImageIO)
