# Turns a SPIR-V binary into a C++ source holding it as a uint32_t array.
# Usage: cmake -DIN=x.spv -DOUT=x_spv.cpp -DNAME=x -P EmbedSpirv.cmake
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" n)
math(EXPR rem "${n} % 8")
if(NOT rem EQUAL 0 OR n EQUAL 0)
  message(FATAL_ERROR "${IN}: not a whole number of 32-bit words")
endif()
# Bytes are little endian on disk: word = b3 b2 b1 b0.
string(REGEX REPLACE "([0-9a-f][0-9a-f])([0-9a-f][0-9a-f])([0-9a-f][0-9a-f])([0-9a-f][0-9a-f])"
       "0x\\4\\3\\2\\1u," words "${hex}")
math(EXPR count "${n} / 8")
file(WRITE ${OUT}.tmp "// generated from ${NAME}.spv\n#include <cstddef>\n#include <cstdint>\nnamespace hoifit::vk {\nextern const uint32_t spv_${NAME}[];\nextern const size_t spv_${NAME}_words;\nconst uint32_t spv_${NAME}[] = {${words}};\nconst size_t spv_${NAME}_words = ${count};\n}\n")
file(RENAME ${OUT}.tmp ${OUT})
