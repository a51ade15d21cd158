add_library(granulate_core config.cpp log.cpp)
target_include_directories(granulate_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(granulate_core PUBLIC yaml-cpp)
