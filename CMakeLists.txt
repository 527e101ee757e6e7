cmake_minimum_required(VERSION 3.20)
project(supervox VERSION 0.1.0 LANGUAGES C CXX)

# Release unless told otherwise: users run this on big meshes.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SV_NATIVE "Compile with -march=native (benchmarks only; binaries do not move between machines)" OFF)
option(SV_WERROR "Treat warnings as errors" OFF)
option(SV_TESTS "Build the ctest suites" ON)
option(SV_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(SupervoxDeps)
# The Fortran module over the in situ API (src/fortran) and the Fortran heat example, when a
# Fortran compiler is there (tools/deps installs gfortran): the rest needs C and C++ alone.
set(SV_FORTRAN OFF)
if(NOT SV_FUZZ)
  include(CheckLanguage)
  check_language(Fortran)
  if(CMAKE_Fortran_COMPILER)
    enable_language(Fortran)
    find_package(MPI REQUIRED COMPONENTS Fortran)
    set(SV_FORTRAN ON)
  else()
    message(WARNING "no Fortran compiler: the Fortran module (use supervox_insitu) and heat_f are not built")
  endif()
endif()

# OpenVDB and OpenImageIO sit in modules the library opens on first use (vdbwrap/module.h):
# built into SV_MODULE_BUILD_DIR, installed into SV_MODULE_INSTALL_DIR.
set(SV_MODULE_BUILD_DIR "${PROJECT_BINARY_DIR}/lib/supervox")
set(SV_MODULE_INSTALL_DIR "${CMAKE_INSTALL_FULL_LIBDIR}/supervox")

# -std=c17 hides M_PI and POSIX calls.
add_compile_definitions($<$<COMPILE_LANGUAGE:C>:_DEFAULT_SOURCE>)

set(SV_WARNINGS -Wall -Wextra)
if(SV_WERROR)
  list(APPEND SV_WARNINGS -Werror)
endif()
set(SV_ARCH_FLAGS "")
if(SV_NATIVE)
  set(SV_ARCH_FLAGS -march=native)
endif()

if(SV_FUZZ)
  # Everything the fuzz targets link is instrumented; only the readers are built.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g -Wno-unknown-pragmas)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(vdbwrap)
add_subdirectory(src)
add_subdirectory(tools)
if(NOT SV_FUZZ)
  include(SupervoxInstall)
endif()

if(SV_TESTS AND NOT SV_FUZZ)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SV_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
