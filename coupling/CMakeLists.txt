# DEM-PBM coupling (two-way triggering). Empty library until the coupled study lands.
add_library(granulate_coupling coupling.cpp)
target_link_libraries(granulate_coupling PUBLIC granulate_dem granulate_pbm)
