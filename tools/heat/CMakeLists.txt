# The in situ example: an explicit heat solver rendering through supervox/insitu.h (docs/insitu.md).
add_executable(heat heat.c heat_fe.c heat_halo.c)
target_compile_options(heat PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_link_libraries(heat PRIVATE supervox_lib OpenMP::OpenMP_C MPI::MPI_C m)
