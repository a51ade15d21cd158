# Population balance model (issue: PBM solver). Empty library until that work lands; it will use SUNDIALS CVODE.
add_library(granulate_pbm pbm.cpp)
target_include_directories(granulate_pbm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granulate_pbm PUBLIC granulate_core SUNDIALS::cvode_shared Eigen3::Eigen)
