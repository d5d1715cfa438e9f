mg_library(mg_format_common SOURCES
  atomic_file.cpp binary_io.cpp content_hash.cpp crc32c.cpp mapped_file.cpp)
mg_gtest(format_common_test SOURCES format_common_test.cpp LINKS mg_format_common)
