# Every dependency is a Debian package (tools/deps installs them).
find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS C)
find_package(EXPAT REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(LZMA REQUIRED IMPORTED_TARGET liblzma)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
# Debian's libexodusii-dev: a static libexoIIv2c over netCDF (libnetcdf-dev), no package files.
find_path(EXODUS_INCLUDE_DIR exodusII.h REQUIRED)
find_library(EXODUS_LIBRARY exoIIv2c REQUIRED)
pkg_check_modules(NETCDF REQUIRED IMPORTED_TARGET netcdf)
add_library(EXODUS::EXODUS UNKNOWN IMPORTED)
set_target_properties(EXODUS::EXODUS PROPERTIES IMPORTED_LOCATION "${EXODUS_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${EXODUS_INCLUDE_DIR}"
                      INTERFACE_LINK_LIBRARIES PkgConfig::NETCDF)

if(NOT SV_FUZZ)
  find_package(MPI REQUIRED COMPONENTS C)
  find_package(PNG REQUIRED) # libpng-dev: PNG files without OpenImageIO
  find_package(Freetype REQUIRED) # libfreetype-dev: the text of annotations
  pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd) # libmicrohttpd-dev: supervox serve
  find_package(embree 3 REQUIRED) # libembree-dev: rays against surfaces drawn in the volume

  # Debian's libmetis-dev ships neither a pkg-config file nor a CMake package.
  find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
  find_library(METIS_LIBRARY metis REQUIRED)
  add_library(METIS::METIS UNKNOWN IMPORTED)
  set_target_properties(METIS::METIS PROPERTIES IMPORTED_LOCATION "${METIS_LIBRARY}"
                        INTERFACE_INCLUDE_DIRECTORIES "${METIS_INCLUDE_DIR}")

  # OpenVDB ships a find module, not a config package.
  list(APPEND CMAKE_MODULE_PATH "/usr/lib/x86_64-linux-gnu/cmake/OpenVDB")
  find_package(OpenVDB REQUIRED)

  find_package(OpenImageIO CONFIG REQUIRED)
  # Debian's OpenImageIO config names /usr/include/opencv4, which is not installed.
  foreach(tgt OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
    if(TARGET ${tgt})
      get_target_property(_inc ${tgt} INTERFACE_INCLUDE_DIRECTORIES)
      if(_inc)
        list(FILTER _inc EXCLUDE REGEX "opencv4")
        set_target_properties(${tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
      endif()
    endif()
  endforeach()
endif()
