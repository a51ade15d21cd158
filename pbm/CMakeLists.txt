# Population balance model: sectional 1-D and solid x liquid solvers on CVODE, multi-compartment, `granulate pbm`.
add_library(granulate_pbm mechanisms.cpp cvode.cpp model.cpp liquid.cpp aggregation2d.cpp output.cpp run.cpp)
target_include_directories(granulate_pbm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(granulate_pbm PUBLIC granulate_core SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
  SUNDIALS::sunlinsoldense_shared SUNDIALS::sunlinsolspgmr_shared SUNDIALS::sunmatrixdense_shared Eigen3::Eigen
  ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
