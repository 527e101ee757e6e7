# What `cmake --install` puts under the prefix: the public headers, libsupervox.so and
# libsupervox.a (each the objects of supervox_lib, sv_core and sv_vdbwrap, compiled once), the
# Fortran module when gfortran is there (fortran/supervox_insitu.mod, libsupervox_fortran.so and .a:
# supervox::supervox_fortran), the
# supervox command, the docs, a CMake package (find_package(supervox): supervox::supervox, and
# with COMPONENTS static supervox::supervox_static) and a pkg-config file.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The in-tree libraries whose objects make the installed ones (a new static library of the
# project goes here too).
set(SV_INSTALL_PARTS supervox_lib sv_core sv_vdbwrap)
set(SV_INSTALL_OBJECTS "")
set(SV_INSTALL_DEPS "")
foreach(part ${SV_INSTALL_PARTS})
  list(APPEND SV_INSTALL_OBJECTS $<TARGET_OBJECTS:${part}>)
  get_target_property(_libs ${part} LINK_LIBRARIES)
  if(_libs)
    list(APPEND SV_INSTALL_DEPS ${_libs})
  endif()
endforeach()
list(REMOVE_DUPLICATES SV_INSTALL_DEPS)
list(REMOVE_ITEM SV_INSTALL_DEPS ${SV_INSTALL_PARTS})
# What a consumer compiles against (par.h includes <mpi.h>) and links beside; the rest is private.
set(SV_INSTALL_PUBLIC_DEPS MPI::MPI_C OpenMP::OpenMP_C)
list(REMOVE_ITEM SV_INSTALL_DEPS ${SV_INSTALL_PUBLIC_DEPS})

# 0.x: every minor version may break the ABI, so it is part of the soname.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(SV_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  set(SV_COMPATIBILITY SameMinorVersion)
else()
  set(SV_SOVERSION ${PROJECT_VERSION_MAJOR})
  set(SV_COMPATIBILITY SameMajorVersion)
endif()

foreach(kind SHARED STATIC)
  string(TOLOWER ${kind} k)
  add_library(supervox_${k} ${kind} ${SV_INSTALL_OBJECTS})
  add_library(supervox::supervox_${k} ALIAS supervox_${k})
  target_include_directories(supervox_${k} INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(supervox_${k} PUBLIC ${SV_INSTALL_PUBLIC_DEPS} PRIVATE ${SV_INSTALL_DEPS})
  # own folder: supervox_lib is libsupervox.a too (build/src)
  set_target_properties(supervox_${k} PROPERTIES OUTPUT_NAME supervox LINKER_LANGUAGE CXX
                        LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
endforeach()
set_target_properties(supervox_shared PROPERTIES EXPORT_NAME supervox VERSION ${PROJECT_VERSION} SOVERSION ${SV_SOVERSION})
set_target_properties(supervox_static PROPERTIES EXPORT_NAME supervox_static)
add_library(supervox::supervox ALIAS supervox_shared)

# The Fortran module's library (use supervox_insitu), over libsupervox, and its .mod beside the
# headers, in a folder of its own (a C file of the consumer sees no short header names through it):
# gfortran's modules are the compiler's own, so they go with the library that made them.
if(SV_FORTRAN)
  foreach(kind SHARED STATIC)
    string(TOLOWER ${kind} k)
    add_library(supervox_fortran_${k} ${kind} $<TARGET_OBJECTS:supervox_fortran_lib>)
    add_library(supervox::supervox_fortran_${k} ALIAS supervox_fortran_${k})
    target_include_directories(supervox_fortran_${k} INTERFACE $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/fortran>
                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/supervox/fortran>)
    target_link_libraries(supervox_fortran_${k} PUBLIC supervox_${k})
    set_target_properties(supervox_fortran_${k} PROPERTIES OUTPUT_NAME supervox_fortran LINKER_LANGUAGE Fortran
                          LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
  endforeach()
  # $ORIGIN: a program's RUNPATH does not reach the libraries its libraries need (libsupervox.so)
  set_target_properties(supervox_fortran_shared PROPERTIES EXPORT_NAME supervox_fortran VERSION ${PROJECT_VERSION}
                        SOVERSION ${SV_SOVERSION} INSTALL_RPATH "$ORIGIN")
  set_target_properties(supervox_fortran_static PROPERTIES EXPORT_NAME supervox_fortran_static)
endif()

set(SV_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/supervox)
install(TARGETS supervox_shared EXPORT supervoxTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT development)
install(TARGETS supervox_static EXPORT supervoxStaticTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT development)
if(SV_FORTRAN)
  install(TARGETS supervox_fortran_shared EXPORT supervoxTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT development)
  install(TARGETS supervox_fortran_static EXPORT supervoxStaticTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          COMPONENT development)
  install(FILES ${PROJECT_BINARY_DIR}/fortran/supervox_insitu.mod DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/supervox/fortran
          COMPONENT development)
endif()
install(TARGETS supervox RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/supervox DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT development
        FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT doc)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT doc)
# The web viewer beside bin/supervox, where `supervox serve` looks for it (bin/../share/supervox/viewer).
install(FILES ${PROJECT_SOURCE_DIR}/tools/viewer/index.html ${PROJECT_SOURCE_DIR}/tools/viewer/viewer.js
              ${PROJECT_SOURCE_DIR}/tools/viewer/viewer.css DESTINATION ${CMAKE_INSTALL_DATADIR}/supervox/viewer COMPONENT runtime)

install(EXPORT supervoxTargets NAMESPACE supervox:: DESTINATION ${SV_CMAKE_DIR} COMPONENT development)
install(EXPORT supervoxStaticTargets NAMESPACE supervox:: DESTINATION ${SV_CMAKE_DIR} COMPONENT development)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/supervoxConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/supervoxConfig.cmake INSTALL_DESTINATION ${SV_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/supervoxConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY ${SV_COMPATIBILITY})
# The static library's dependencies are found as the project's own build finds them.
install(FILES ${PROJECT_BINARY_DIR}/supervoxConfig.cmake ${PROJECT_BINARY_DIR}/supervoxConfigVersion.cmake
        DESTINATION ${SV_CMAKE_DIR} COMPONENT development)
install(FILES ${CMAKE_CURRENT_LIST_DIR}/SupervoxDeps.cmake DESTINATION ${SV_CMAKE_DIR}
        RENAME supervoxStaticDependencies.cmake COMPONENT development)

# pkg-config: relocatable (the prefix is found from the .pc file's own folder), MPI's flags as
# FindMPI found them; Requires.private and Libs.private for `pkg-config --static`.
file(RELATIVE_PATH SV_PC_UP /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
string(REGEX REPLACE "/$" "" SV_PC_UP "${SV_PC_UP}")
set(SV_PC_CFLAGS "")
foreach(dir ${MPI_C_INCLUDE_DIRS})
  string(APPEND SV_PC_CFLAGS " -I${dir}")
endforeach()
foreach(opt ${MPI_C_COMPILE_OPTIONS})
  string(APPEND SV_PC_CFLAGS " ${opt}")
endforeach()
set(SV_PC_LIBS "")
foreach(lib ${MPI_C_LIBRARIES})
  string(APPEND SV_PC_LIBS " ${lib}")
endforeach()
string(APPEND SV_PC_LIBS " ${MPI_C_LINK_FLAGS}")
string(STRIP "${SV_PC_LIBS}" SV_PC_LIBS)
# OpenVDB and OpenImageIO are the modules' (lib/supervox/), opened at run time, not linked.
set(SV_PC_PRIVATE "${METIS_LIBRARY} ${EXODUS_LIBRARY} -lembree3 ${OpenMP_C_FLAGS} -lpthread -ldl -lm")
configure_file(${CMAKE_CURRENT_LIST_DIR}/supervox.pc.in ${PROJECT_BINARY_DIR}/supervox.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/supervox.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT development)
