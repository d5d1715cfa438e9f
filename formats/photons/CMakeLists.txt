mg_library(mg_format_photons SOURCES photon_file.cpp photon_reader.cpp photon_layout.cpp photon_set.cpp
  LINKS mg_format_common)
mg_gtest(photon_file_test SOURCES photon_file_test.cpp photon_corruption_test.cpp photon_golden_test.cpp
  photon_set_test.cpp
  LINKS mg_format_photons)
