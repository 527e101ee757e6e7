# sv_core: errors, logging, allocation, byte sources, atomic files (no dependencies).
# supervox: the library, one folder per module.
set(SV_CORE_SOURCES core/status.c core/log.c core/alloc.c core/bytes.c core/atomic_file.c core/files.c core/select.c core/serial.c core/xml.c)
set(SV_MESH_SOURCES mesh/scalar.c mesh/mesh.c mesh/mesh_merge.c)
set(SV_CELL_SOURCES cell/shape.c cell/faces.c cell/locate.c)
set(SV_LOCATE_SOURCES locate/bvh.c locate/locator.c)
set(SV_IO_SOURCES io/vtk_cell_types.c io/vtk_cells.c io/decode.c io/binblock.c io/structured.c io/vtu_read.c io/exodus_read.c
    io/legacy_read.c io/read_common.c io/dataset.c io/vtu_write.c)
set(SV_IO_LIBS EXPAT::EXPAT ZLIB::ZLIB PkgConfig::SODIUM PkgConfig::LZ4 PkgConfig::LZMA EXODUS::EXODUS)

add_library(sv_core STATIC ${SV_CORE_SOURCES})
target_include_directories(sv_core PUBLIC ${PROJECT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(sv_core PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_link_libraries(sv_core PUBLIC m)

if(SV_FUZZ)
  # Only what the readers need, instrumented by the fuzz targets' flags.
  add_library(sv_readers STATIC ${SV_MESH_SOURCES} ${SV_IO_SOURCES})
  target_link_libraries(sv_readers PUBLIC sv_core ${SV_IO_LIBS} OpenMP::OpenMP_C)
  return()
endif()

set(SV_GEN_SOURCES gen/rng.c gen/lattice.c gen/fields.c gen/shape_box.c gen/shape_shell.c
    gen/shape_fault.c gen/partition.c gen/gen.c)
set(SV_PARTITION_SOURCES partition/cells.c partition/piece.c)
set(SV_QUALITY_SOURCES mesh/quality.c)
set(SV_PAR_SOURCES par/par_comm.c par/par_read.c par/par_volume.c par/par_composite.c par/par_render.c par/par_refine.c par/par_merge.c par/par_gradient.c par/par_balance.c par/par_split.c par/par_mesh_bytes.c par/par_plan.c par/par_split_heavy.c par/par_block_msg.c par/par_gather.c par/par_surface.c)
set(SV_RESAMPLE_SOURCES layout/layout.c resample/map.c resample/cell_samples.c resample/gather.c
    gradient/coloring.c gradient/vertex_gradient.c gradient/voxel_gradient.c
    bono/opacity.c bono/bono.c bono/bono_io.c)
set(SV_RENDER_SOURCES render/camera.c render/camera_path.c render/transfer.c render/presets.c render/color_space.c render/raycast.c render/preintegrate.c render/refine.c render/refine_ranks.c render/frame_cast.c render/render.c render/surface_hits.c render/reference.c
    composite/composite.c)
set(SV_CONTROL_SOURCES control/options.c control/json_options.c control/source_options.c control/picture.c control/picture_scene.c)
set(SV_INSITU_SOURCES insitu/insitu.c insitu/insitu_control.c insitu/insitu_write.c insitu/insitu_fortran.c)
set(SV_PIPELINE_SOURCES pipeline/choices.c pipeline/cache.c pipeline/source_get.c pipeline/source.c pipeline/source_surface.c pipeline/frame.c)
set(SV_IMAGE_SOURCES image/image.c image/png.c image/movie.c annotate/annotate.c)
set(SV_SURFACE_SOURCES surface/isosurface.c surface/normals.c surface/slice.c surface/slice_polygons.c surface/cell_bins.c surface/boundary.c surface/point_average.c surface/surface_write.c surface/surface_glb.c surface/extract.c surface/intervals_io.c
    scene/scene.c)
set(SV_STORE_SOURCES store/hash.c store/fingerprint.c store/store.c store/index.c store/cleanup.c store/entry_write.c store/entry_read.c store/block_codec.c)

# ParaView's presets (render/paraview_presets.json) built into the library as data.
set(SV_PRESETS_C ${CMAKE_CURRENT_BINARY_DIR}/paraview_presets_data.c)
add_custom_command(OUTPUT ${SV_PRESETS_C}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/render/paraview_presets.json -DOUTPUT=${SV_PRESETS_C}
          -DNAME=sv_paraview_presets_json -P ${CMAKE_CURRENT_SOURCE_DIR}/render/embed_file.cmake
  DEPENDS render/paraview_presets.json render/embed_file.cmake VERBATIM)

add_library(supervox_lib STATIC ${SV_PRESETS_C} volume/volume.c volume/volume_raw.c volume/volume_vti.c volume/volume_vdb.c volume/vdb_describe.c volume/volume_probe.c ${SV_MESH_SOURCES} ${SV_CELL_SOURCES} ${SV_LOCATE_SOURCES} ${SV_IO_SOURCES}
            ${SV_GEN_SOURCES} ${SV_PARTITION_SOURCES} ${SV_QUALITY_SOURCES} ${SV_PAR_SOURCES}
            ${SV_RESAMPLE_SOURCES} ${SV_STORE_SOURCES} ${SV_RENDER_SOURCES} ${SV_PIPELINE_SOURCES} ${SV_CONTROL_SOURCES} ${SV_INSITU_SOURCES}
            ${SV_IMAGE_SOURCES} ${SV_SURFACE_SOURCES})
target_include_directories(supervox_lib PUBLIC ${PROJECT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/vdbwrap)
target_compile_options(supervox_lib PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_compile_definitions(supervox_lib PRIVATE SV_VERSION="${PROJECT_VERSION}")
target_link_libraries(supervox_lib PUBLIC sv_core sv_vdbwrap ${SV_IO_LIBS} OpenMP::OpenMP_C MPI::MPI_C METIS::METIS
                      PkgConfig::CJSON PkgConfig::XXHASH PNG::PNG Freetype::Freetype embree m)
set_target_properties(supervox_lib PROPERTIES OUTPUT_NAME supervox)
# The Fortran 2008 module over the in situ API (use supervox_insitu): libsupervox_fortran, its
# .mod in build/fortran (installed in include/supervox/fortran).
if(SV_FORTRAN)
  add_library(supervox_fortran_lib STATIC fortran/supervox_insitu.f90)
  set_target_properties(supervox_fortran_lib PROPERTIES OUTPUT_NAME supervox_fortran
                        Fortran_MODULE_DIRECTORY ${PROJECT_BINARY_DIR}/fortran)
  target_include_directories(supervox_fortran_lib INTERFACE ${PROJECT_BINARY_DIR}/fortran)
  target_link_libraries(supervox_fortran_lib PUBLIC supervox_lib)
endif()

# Hidden unless marked SV_API (status.h): the shared library made of these objects exports its
# public API alone; static linking is unaffected.
set_target_properties(sv_core supervox_lib PROPERTIES C_VISIBILITY_PRESET hidden)
