add_library(granulate_dem
  config.cpp mesh.cpp walls.cpp neighbor.cpp system.cpp granulator.cpp setup.cpp
  output.cpp checkpoint.cpp runner.cpp scale.cpp wet.cpp wet_diagnostics.cpp particle_file.cpp window.cpp)
target_include_directories(granulate_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(granulate_dem PUBLIC granulate_core OpenMP::OpenMP_CXX ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
