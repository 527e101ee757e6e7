# cmake -DINPUT=FILE -DOUTPUT=FILE.c -DNAME=symbol -P embed_file.cmake: a C file defining
# `const char NAME[]` (INPUT's bytes and a NUL) and `const size_t NAME_size`, so data ships
# inside the library (no file to find at run time).
file(READ "${INPUT}" hex HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
string(REGEX REPLACE "((0x[0-9a-f][0-9a-f],){24})" "\\1\n" bytes "${bytes}")
get_filename_component(from "${INPUT}" NAME)
file(WRITE "${OUTPUT}.tmp" "/* Generated from ${from} by embed_file.cmake: do not edit. */\n#include <stddef.h>\n"
     "extern const char ${NAME}[];\nextern const size_t ${NAME}_size;\n"
     "const char ${NAME}[] = {\n${bytes}0x00};\nconst size_t ${NAME}_size = sizeof ${NAME} - 1;\n")
file(RENAME "${OUTPUT}.tmp" "${OUTPUT}")
