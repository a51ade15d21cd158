# DEM-PBM coupling: compartments, DEM statistics for a PBM (kernels.h5), and (next) the two-way coupled run.
add_library(granulate_coupling compartments.cpp granules.cpp statistics.cpp export.cpp pbm_kernels.cpp resample.cpp dem_source.cpp checkpoint.cpp couple_inputs.cpp couple.cpp replay.cpp)
target_include_directories(granulate_coupling PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granulate_coupling PUBLIC granulate_dem granulate_pbm)
