mg_library(mg_lights SOURCES light_distribution.cpp LINKS mg_scene)
