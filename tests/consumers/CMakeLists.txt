# A project using the installed supervox through its CMake package: libsupervox.so by default,
# libsupervox.a with -DHYBRID_STATIC=ON (its dependencies are then found too).
cmake_minimum_required(VERSION 3.20)
project(hybrid_render C)
option(HYBRID_STATIC "link the static library" OFF)

add_executable(hybrid_render hybrid_render.c)
if(HYBRID_STATIC)
  enable_language(CXX) # OpenVDB, inside libsupervox.a, is C++
  find_package(supervox REQUIRED COMPONENTS static)
  target_link_libraries(hybrid_render PRIVATE supervox::supervox_static m)
else()
  find_package(supervox REQUIRED)
  target_link_libraries(hybrid_render PRIVATE supervox::supervox m)
endif()
