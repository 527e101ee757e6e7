# A Fortran project using the installed supervox's module through its CMake package.
cmake_minimum_required(VERSION 3.20)
project(insitu_box C Fortran) # C too: the package finds MPI for C (supervox::supervox)
find_package(MPI REQUIRED COMPONENTS Fortran)
find_package(supervox REQUIRED)
add_executable(insitu_box insitu_box.f90)
target_link_libraries(insitu_box PRIVATE supervox::supervox_fortran MPI::MPI_Fortran)
