mg_library(mg_core SOURCES cli.cpp json_reader.cpp progress.cpp signals.cpp stats.cpp stdio_args.cpp LINKS mg_format_common TBB::tbb)
mg_gtest(core_test SOURCES core_test.cpp LINKS mg_core)
