# mg-export-vdb: photon files and layers as OpenVDB PointDataGrids (and an irradiance volume).
# Built only when the layer format library is part of the build (it reads both formats).
if(TARGET mg_format_layer AND TARGET mg_format_photons)
  mg_library(mg_export_vdb SOURCES vdb_export.cpp
    LINKS OpenVDB::openvdb mg_format_photons mg_format_layer mg_core)
  mg_executable(mg-export-vdb SOURCES main.cpp LINKS mg_export_vdb)
  mg_gtest(export_vdb_test SOURCES export_vdb_test.cpp LINKS mg_export_vdb)
endif()
