add_executable(supervox main.c cli.c cli_mpi.c cmd_info.c cmd_probe.c cmd_gen.c cmd_partition.c cmd_resample.c cmd_store.c cmd_export.c cmd_render.c cmd_compare.c cmd_colormaps.c cmd_surface.c json_options.c cmd_serve.c serve_config.c serve_http.c serve_work.c serve_surface.c control.c outputs.c series.c)
target_compile_options(supervox PRIVATE ${SV_WARNINGS} ${SV_ARCH_FLAGS})
target_compile_definitions(supervox PRIVATE SV_VERSION="${PROJECT_VERSION}"
                           SV_VIEWER_SOURCE_DIR="${PROJECT_SOURCE_DIR}/tools/viewer")
# libmicrohttpd's header only: serve opens the library itself (serve_http.c), so other commands do not load it
target_include_directories(supervox PRIVATE ${MHD_INCLUDE_DIRS})
target_link_libraries(supervox PRIVATE supervox_lib Threads::Threads ${CMAKE_DL_LIBS})
