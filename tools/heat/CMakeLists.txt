# The in situ example: an explicit heat solver rendering through supervox/insitu.h (docs/insitu.md).
add_executable(heat heat.c heat_fe.c heat_halo.c)
target_compile_options(heat PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_link_libraries(heat PRIVATE supervox_lib OpenMP::OpenMP_C MPI::MPI_C m)

# The same driver in Fortran 2008 (use mpi, use supervox_insitu).
if(SV_FORTRAN)
  add_executable(heat_f heat_f.f90)
  target_link_libraries(heat_f PRIVATE supervox_fortran_lib MPI::MPI_Fortran)
  set_target_properties(heat_f PROPERTIES LINKER_LANGUAGE Fortran Fortran_MODULE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/mod)
endif()
