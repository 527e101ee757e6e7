# ctest suites. Data: fixtures written by VTK (tests/fixtures), meshes from `supervox gen`, and
# ../shared/realdata when it exists (those tests skip otherwise).
set(SV_FIXTURES ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
if(DEFINED ENV{SV_REALDATA})
  set(SV_REALDATA "$ENV{SV_REALDATA}")
else()
  get_filename_component(SV_REALDATA "${PROJECT_SOURCE_DIR}/../shared/realdata" ABSOLUTE)
endif()
set(SV_PYTHON /usr/bin/python3)

function(sv_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE supervox_lib)
  target_compile_options(${name} PRIVATE ${SV_WARNINGS})
  target_compile_definitions(${name} PRIVATE SV_FIXTURES="${SV_FIXTURES}" SV_REALDATA="${SV_REALDATA}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endfunction()

sv_test(test_files)
sv_test(test_cell)
sv_test(test_readers)
sv_test(test_gen)
sv_test(test_probe)

# The fuzz targets, replayed over the fixtures and the saved findings.
foreach(t fuzz_vtu fuzz_legacy fuzz_dataset)
  add_executable(replay_${t} fuzz/${t}.c fuzz/replay_main.c)
  target_link_libraries(replay_${t} PRIVATE supervox_lib)
  add_test(NAME replay_${t} COMMAND replay_${t} ${SV_FIXTURES} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions)
endforeach()
sv_test(test_malformed)
sv_test(test_vdbwrap)
sv_test(test_image)
sv_test(test_annotate)
sv_test(test_camera_path)
sv_test(test_exodus)
sv_test(test_surface)
sv_test(test_slice)
sv_test(test_surface_store)
target_compile_definitions(test_image PRIVATE SV_TEST_MODULE_BUILD_DIR="${SV_MODULE_BUILD_DIR}")

# MPI tests: the same program at several rank counts (oversubscribed beyond the 2 cores).
function(sv_mpi_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE supervox_lib)
  target_compile_options(${name} PRIVATE ${SV_WARNINGS})
  foreach(n ${ARGN})
    add_test(NAME ${name}_np${n}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${n} --oversubscribe --bind-to none
                     ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${name}> ${MPIEXEC_POSTFLAGS})
    set_tests_properties(${name}_np${n} PROPERTIES TIMEOUT 300 PROCESSORS 2
      ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
  endforeach()
endfunction()
sv_mpi_test(test_mpi_read 1 2 3 4)
sv_mpi_test(test_mpi_render 1 2 3 4 8)
sv_mpi_test(test_mpi_split 1 2 3 4 8)
sv_mpi_test(test_pipeline 1 2 3 4)
target_compile_definitions(test_pipeline PRIVATE SV_VERSION_EXPECTED="${PROJECT_VERSION}")
# supervox's own communicator: made once per user communicator, errors returned (issue 14)
sv_mpi_test(test_mpi_comm 1 2)
# surfaces drawn in the volume, whole frames and over ranks (issue 18)
sv_mpi_test(test_scene 1 2 3)
sv_mpi_test(test_insitu 1 2 3)

# The command line, and the real meshes of ../shared/realdata (skipped when absent).
add_test(NAME test_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py $<TARGET_FILE:supervox>
         ${SV_FIXTURES} ${CMAKE_CURRENT_BINARY_DIR}/cli_work)
add_test(NAME test_realdata_info COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_realdata.py
         $<TARGET_FILE:supervox> ${SV_REALDATA} info)
add_test(NAME test_realdata_probe COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_realdata.py
         $<TARGET_FILE:supervox> ${SV_REALDATA} probe)
set_tests_properties(test_cli test_realdata_info test_realdata_probe PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
sv_test(test_resample)
sv_test(test_gradient)
sv_test(test_bono)
sv_test(test_store)
sv_test(test_render)
add_test(NAME test_realdata_resample COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_realdata.py
         $<TARGET_FILE:supervox> ${SV_REALDATA} resample ${CMAKE_CURRENT_BINARY_DIR}/realdata_resample)
set_tests_properties(test_realdata_resample PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_test(NAME test_realdata_render COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_realdata.py
         $<TARGET_FILE:supervox> ${SV_REALDATA} render ${CMAKE_CURRENT_BINARY_DIR}/realdata_render)
set_tests_properties(test_realdata_render PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_test(NAME test_realdata_exodus COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_realdata.py
         $<TARGET_FILE:supervox> ${SV_REALDATA} exodus ${CMAKE_CURRENT_BINARY_DIR}/realdata_exodus)
set_tests_properties(test_realdata_exodus PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_test(NAME test_realdata_surface COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_realdata.py
         $<TARGET_FILE:supervox> ${SV_REALDATA} surface ${CMAKE_CURRENT_BINARY_DIR}/realdata_surface)
set_tests_properties(test_realdata_surface PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# The volume store and .vdb export/import through the command, checked with vdb_print and pyopenvdb.
add_test(NAME test_store_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_store_cli.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/store_cli_work)
set_tests_properties(test_store_cli PROPERTIES TIMEOUT 600)
add_test(NAME test_render_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/render_cli_work)
set_tests_properties(test_render_cli PROPERTIES TIMEOUT 600)
# VTK image data and structured grids (.vti, .vts) written by VTK itself.
add_test(NAME test_structured_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_structured_cli.py
         $<TARGET_FILE:supervox> ${CMAKE_CURRENT_BINARY_DIR}/structured_cli_work)
# Isosurfaces as geometry, read back and compared by VTK.
add_test(NAME test_surface_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_surface_cli.py
         $<TARGET_FILE:supervox> ${CMAKE_CURRENT_BINARY_DIR}/surface_cli_work)
# Surfaces drawn in the volume by the command, a control file and ranks (issue 18).
add_test(NAME test_render_surfaces COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_render_surfaces.py
         $<TARGET_FILE:supervox> ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/render_surfaces_work)
set_tests_properties(test_render_surfaces PROPERTIES TIMEOUT 600 PROCESSORS 2)
# Camera paths and movies (decoded back with FFmpeg).
add_test(NAME test_animation COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_animation.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/animation_work)
set_tests_properties(test_animation PROPERTIES TIMEOUT 600)

# The command under mpirun: 1-8 ranks x 1-2 threads against a plain run, and failures.
add_test(NAME test_mpi_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_cli.py $<TARGET_FILE:supervox>
         ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/mpi_cli_work)
set_tests_properties(test_mpi_cli PROPERTIES TIMEOUT 600 PROCESSORS 2)

# In situ as a simulation uses it: the C and Fortran heat examples at 1-3 ranks against the post
# hoc path (each step written as .pvtu, then supervox render), and failures reaching the solver.
if(SV_FORTRAN)
  set(SV_HEAT_F $<TARGET_FILE:heat_f>)
else()
  set(SV_HEAT_F none) # no Fortran compiler: the Fortran example is left out (said in the test's output)
endif()
add_test(NAME test_insitu_examples COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_insitu.py $<TARGET_FILE:supervox>
         $<TARGET_FILE:heat> ${SV_HEAT_F} ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/insitu_work)
set_tests_properties(test_insitu_examples PROPERTIES TIMEOUT 600 PROCESSORS 2)

# What the hostile review found (issue 13): outputs over inputs and non-regular files, pieces
# outside a .pvtu's folder, FIFO inputs, store entries of another key and debris, killed writers,
# a big preset, messages; and a full disk on a small tmpfs (skipped where none can be mounted).
add_test(NAME test_safety_cli COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_safety_cli.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/safety_cli_work)
add_test(NAME test_full_disk COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_full_disk.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/full_disk_work)
set_tests_properties(test_safety_cli test_full_disk PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# Installation (issue 14): `cmake --install` into a temporary prefix, the consumer in
# tests/consumers built against it (CMake package and pkg-config, shared and static), its
# picture against the installed command's.
add_test(NAME test_install COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_install.py ${CMAKE_COMMAND}
         ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/consumers ${PROJECT_SOURCE_DIR} ${PROJECT_VERSION})
set_tests_properties(test_install PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# Layering and surface (issue 14): tools/ includes public headers only, src/ nothing of tools/,
# render, store and par not resample.h; libsupervox.so exports its SV_API functions and nothing else.
add_test(NAME test_color_spaces COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_color_spaces.py
         $<TARGET_FILE:supervox_shared> $<TARGET_FILE:supervox> ${CMAKE_CURRENT_BINARY_DIR}/color_spaces_work)
add_test(NAME test_layering COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_layering.py ${PROJECT_SOURCE_DIR}
         $<TARGET_FILE:supervox_shared>)

# The server (issue 15): the API's images against supervox render's at 1 and 3 ranks, datasets,
# residency, bad requests, tokens, SIGTERM; on 127.0.0.1 only, every server stopped by the test.
add_test(NAME test_serve COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_serve.py $<TARGET_FILE:supervox>
         ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/serve_work)
set_tests_properties(test_serve PROPERTIES TIMEOUT 600 PROCESSORS 2)
# A bounded soak (15 s, 8 clients, malformed requests among them) of one server.
add_test(NAME test_serve_soak COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_serve_soak.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/serve_soak_work 15)
set_tests_properties(test_serve_soak PROPERTIES TIMEOUT 300 PROCESSORS 2)

# The web viewer (issue 15): tools/viewer in headless Chromium through Selenium against a server on
# 127.0.0.1: drags, the wheel, the transfer-function editor and the controls change the picture, the
# URL reproduces it, the page's PNG is the API's for the same request. Skipped without a browser.
add_test(NAME test_viewer COMMAND ${SV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer.py $<TARGET_FILE:supervox>
         ${CMAKE_CURRENT_BINARY_DIR}/viewer_work)
set_tests_properties(test_viewer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
