mg_library(mg_format_photons SOURCES photon_file.cpp photon_reader.cpp photon_layout.cpp
  LINKS mg_format_common)
mg_gtest(photon_file_test SOURCES photon_file_test.cpp photon_corruption_test.cpp photon_golden_test.cpp
  LINKS mg_format_photons)
