add_library(granulate_core config.cpp log.cpp h5.cpp stop.cpp errors.cpp outdir.cpp text.cpp)
target_include_directories(granulate_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated ${HDF5_INCLUDE_DIRS})
target_link_libraries(granulate_core PUBLIC yaml-cpp ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
