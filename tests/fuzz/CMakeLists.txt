# libFuzzer targets (configure with CC=clang -DSV_FUZZ=ON; tools/fuzz does it).
foreach(t fuzz_vtu fuzz_legacy fuzz_dataset)
  add_executable(${t} ${t}.c)
  target_link_libraries(${t} PRIVATE sv_readers)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
