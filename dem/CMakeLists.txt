add_library(granulate_dem
  config.cpp mesh.cpp walls.cpp neighbor.cpp system.cpp granulator.cpp setup.cpp
  output.cpp checkpoint.cpp runner.cpp scale.cpp wet.cpp damper_network.cpp wet_diagnostics.cpp particle_file.cpp window.cpp pair_batch.cpp bridge_batch.cpp)
# The coupling section of a scene is a plain config struct of coupling/ (header only): the scene reads it,
# the coupling library (which depends on this one) acts on it.
target_include_directories(granulate_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/coupling ${HDF5_INCLUDE_DIRS})
target_link_libraries(granulate_dem PUBLIC granulate_core OpenMP::OpenMP_CXX ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
